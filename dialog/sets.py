"""The handlers of sets ("put all the red blocks in the bowl"; rows of dialog.manager.TABLE).

    command      "put all the red blocks in the bowl": the set grounded (`members`), shown at
                 once and asked about ("Do you mean these three red blocks?"); a plural that
                 fits one object is asked about as that one, and "no" to it shows it with the
                 next likeliest as a set (`no_to_the_only_one`)
    yes          the place grounded and asked about, or "Where should I put them?"
    no, correction  "not the small one" drops members, "only the big ones" keeps those; "no"
                 to a set so narrowed takes a drop back and drops the next member the words
                 may mean; "no" to a set as first shown adds the next likeliest candidate
                 (once); else which of them
    place_all    the place confirmed: each member picked and put there in turn

The arm holds one thing at a time, so a set is moved one by one, and the reply says what
happened to each that did not make it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from dialog import wording
from dialog.forms import plural
from dialog.parse import Utterance
from dialog.protocols import IN, ON
from dialog.turns import Action, Highlight, Reply, State, Step, Task, same, within
from grounding import Candidate, GroundingResult

if TYPE_CHECKING:
    from dialog.manager import DialogManager

_DROP = re.compile(r"^(?:not|except|but not|without|apart from) (?P<x>.+)$")
_KEEP = re.compile(r"^(?:only|just) (?P<x>.+)$")


def _shown(members: list[Candidate]) -> tuple[Highlight, ...]:
    return tuple(Highlight.of(c) for c in members)


def _ask(m: DialogManager, task: Task, lead: str = "") -> Step:
    """Show the set at once and ask about it."""
    assert task.members is not None
    m.task = task
    m.questions += 1
    m.asked = wording.these(len(task.members), task.text)
    return Reply(lead + m.asked, highlights=_shown(task.members)), State.CONFIRM_SET


def command(m: DialogManager, u: Utterance) -> Step:
    """A pick (and place) of a set: every object the words fit, shown and asked about; a
    plural that fits one object only is asked about as that one."""
    assert u.target is not None
    m.ensure_loaded()
    unknown = _unknown_name(m, u.target)
    if unknown is not None:
        return Reply(unknown), State.AWAIT_COMMAND
    found = m.grounder.members(u.target)
    if not found:
        return Reply(f"{wording.none_of(u.target)} {m.prompt()}"), State.AWAIT_COMMAND
    if len(found) == 1:
        result = m.grounder.query(u.target)
        only = Task("pick", u.target, [found[0].box], result=result, then_place=u.place,
                    count=u.count, few=True)  # fmt: skip
        lead = wording.only_one(u.target)
        reply, state = m.ask(only, found[0], [], result)
        return Reply(f"{lead} {reply.say}", reply.highlight, None, (), reply.grounding), state
    lead = ""
    if u.count is not None and u.count != len(found):
        lead = wording.not_that_many(len(found), u.count, u.target) + " "
    task = Task("pick", u.target, [c.box for c in found], then_place=u.place, members=found,
                count=u.count)  # fmt: skip
    return _ask(m, task, lead)


def no_to_the_only_one(m: DialogManager, task: Task, current: Candidate) -> Step | None:
    """ "No" to the one object a plural fits ("I see only one mug. Do you mean the purple
    mug?"): the person means more than one, so it and the next likeliest candidates for the
    words, as many as they said ("both": two) or two, are shown as a set and asked about (the
    models judged the second of two yellow mugs not yellow enough, bench --beyond seeds 2426
    and 2440, and "no" ended the dialogue). None without another candidate: as any "no"."""
    ranked = task.result or m.grounder.query(task.text)  # the command's own ranking
    others = _next_likeliest(ranked, [current], max(2, task.count or 2) - 1)
    if not others:
        return None
    return _ask(m, _narrowed(task, [current, *others]))


def _unknown_name(m: DialogManager, text: str) -> str | None:
    from dialog.beyond import unknown_name

    said = unknown_name(m, text)
    return None if said is None else f"{said} {m.prompt()}"


def _task(m: DialogManager) -> Task:
    task = m.task
    assert task is not None and task.members is not None  # the table's state says so
    return task


def ask_again(m: DialogManager, u: Utterance) -> Step:
    task = _task(m)
    question = wording.these(len(task.members or []), task.text)
    return Reply(wording.answer_please(question), highlights=_shown(task.members or [])), (
        State.CONFIRM_SET
    )


def no(m: DialogManager, u: Utterance) -> Step:
    """ "No" to the whole set. Where the last correction dropped a member ("not the pink one")
    and others of the set may be what it meant, that one is back and the next of them dropped
    instead (the models took a red bottle for the pink one of "not the pink one", seed 2573).
    To a set as first shown, the next likeliest candidate for the words is added, unless the
    set already has as many as the person said (the models captioned one of four mugs "blue
    glass" and left it out, bench --beyond seed 2596); a "no" to that as well goes back to the
    set as it was. Else, and then: which of them."""
    task = _task(m)
    members = task.members or []
    if task.undo is not None and task.undo[1]:
        before, others = task.undo
        kept = [c for c in before if not same(c.box, others[0].box)]
        return _ask(m, _narrowed(task, kept, undo=(before, others[1:])),
                    wording.DROPPED_ANOTHER + " ")  # fmt: skip
    if task.grown is not None:
        m.task = _narrowed(task, task.grown)
        return Reply(wording.WHICH_OF_THEM, highlights=_shown(task.grown)), State.CONFIRM_SET
    if task.undo is None and (task.count is None or task.count > len(members)):
        more = _next_likeliest(m.grounder.query(task.text), members, 1)
        if more:
            return _ask(m, _narrowed(task, [*members, *more], grown=members),
                        wording.ONE_MORE + " ")  # fmt: skip
    return Reply(wording.WHICH_OF_THEM, highlights=_shown(members)), State.CONFIRM_SET


def _narrowed(task: Task, members: list[Candidate], **more: Any) -> Task:
    """The set's task with other members (and `Task` fields in `more`)."""
    return Task("pick", task.text, [c.box for c in members], then_place=task.then_place,
                members=members, count=task.count, **more)  # fmt: skip


def _next_likeliest(
    result: GroundingResult, members: Sequence[Candidate], n: int
) -> list[Candidate]:
    """The `n` candidates `result` ranks first that are not `members`."""
    return [c for c in result.candidates if not within(c.box, _boxes(members))][:n]


def correction(m: DialogManager, u: Utterance) -> Step:
    """Narrow the set: "not the small one" drops the members it means, "only the red ones"
    (or any description) keeps those of the set it fits; a description that fits none of
    the set but other objects is a new set."""
    task = _task(m)
    members = list(task.members or [])
    text = (u.target or "").strip()
    undo = None
    dropped = _DROP.match(text)
    if dropped:
        said = plural(dropped.group("x"))
        gone = [c for c in m.grounder.members(said.text) if within(c.box, task.relevant)]
        if not gone:
            others = [c.box for c in (m.grounder.query(said.text).candidates)
                      if not within(c.box, task.relevant)]  # fmt: skip
            best = m.grounder.query(said.text, exclude=others).target
            gone = [best] if best is not None else []
        if not gone:
            return Reply(f"{wording.not_among(said.text)} {wording.these(len(members), task.text)}",
                         highlights=_shown(members)), State.CONFIRM_SET  # fmt: skip
        undo = (members, _may_mean(m, said.text, members, gone))
        members = [c for c in members if not any(same(c.box, g.box) for g in gone)]
    else:
        kept = _KEEP.match(text)
        said = plural(kept.group("x") if kept else text)
        undo = (members, [])  # narrowed: a "no" adds nothing back
        fits = m.grounder.members(said.text)
        inside = [c for c in fits if within(c.box, task.relevant)]
        if not fits:
            result = m.grounder.query(said.text)
            return Reply(f"{wording.not_seen(said.text, result)} "
                         f"{wording.these(len(members), task.text)}",
                         highlights=_shown(members)), State.CONFIRM_SET  # fmt: skip
        members = inside or fits
    if not members:
        return Reply(f"{wording.NONE_LEFT} {m.prompt()}"), State.AWAIT_COMMAND
    return _ask(m, _narrowed(task, members, undo=undo))


def _may_mean(
    m: DialogManager, text: str, members: list[Candidate], gone: list[Candidate]
) -> list[Candidate]:
    """The members but `gone` in the order the grounder ranks them for `text` (the words of a
    drop), the likeliest first."""
    out: list[Candidate] = []
    for r in m.grounder.query(text).candidates:
        out += [
            c
            for c in members
            if same(c.box, r.box) and not within(c.box, [*_boxes(gone), *_boxes(out)])
        ]
    return out


def _boxes(candidates: Sequence[Candidate]) -> list[Sequence[float]]:
    return [c.box for c in candidates]


def yes(m: DialogManager, u: Utterance) -> Step:
    """The set is right: where it goes, asked about, or asked for."""
    task = _task(m)
    if task.then_place:
        return _ground_place(m, task, task.then_place)
    return where_again(m, u)


def where_again(m: DialogManager, u: Utterance) -> Step:
    task = _task(m)
    m.asked = wording.WHERE_TO_PUT_THEM
    return Reply(wording.WHERE_TO_PUT_THEM, highlights=_shown(task.members or [])), (
        State.AWAIT_SET_PLACE
    )


def place_command(m: DialogManager, u: Utterance) -> Step:
    """Where to put the set ("in the bowl", "put them on the plate")."""
    where = u.place or u.target
    if not where:
        return where_again(m, u)
    return _ground_place(m, _task(m), where)


def _ground_place(m: DialogManager, task: Task, where: str) -> Step:
    """Ground where the set goes (never one of the set) and ask about it."""
    members = task.members or []
    if m.names.use(where) is not None:
        return m.ground(Task("place", where, [], members=members, of=task.text))
    result = m.grounder.query(where, exclude=[c.box for c in members])
    if result.target is None:
        say = f"{wording.not_seen(where, result)} {wording.WHERE_TO_PUT_THEM}"
        return Reply(say, highlights=_shown(members), grounding=result), State.AWAIT_SET_PLACE
    relevant = [c.box for c in result.candidates if c.relevant and not within(c.box, task.relevant)]
    return m.next_candidate(Task("place", where, relevant, members=members, of=task.text), result)


def place_all(m: DialogManager, task: Task, target: Candidate) -> Step:
    """Pick each member in turn, the largest first (the smaller then fit beside it), and put it
    on / in `target`, each leaving room for the next; say how many made it and why the others
    did not. A member the target cannot take is put back where it was."""
    members = [c for c in task.members or [] if not same(c.box, target.box)]
    members.sort(key=lambda c: -_footprint(c))
    said = task.of or "the thing"  # the set's own words
    where = wording.in_their_words(target.caption, task.text)
    if target.centroid is None:
        return Reply(wording.no_depth(where, m.prompt())), State.AWAIT_COMMAND
    actions: list[Action] = []
    done, missed, relation = 0, [], ON
    for k, member in enumerate(members):
        name = wording.in_their_words(member.caption, said)
        then = [(c.centroid, m.extent(c)) for c in members[k + 1 :] if c.centroid is not None]
        why = _move_one(m, member, target, name, actions, then)
        if why is None:
            done += 1
            relation = m.last_relation or relation
        else:
            missed.append((k, name, why))
    relation = m.last_relation or relation
    say = wording.set_placed(done, len(members), said, relation, where, missed)
    return Reply(f"{say} {m.prompt()}", Highlight.of(target), actions=tuple(actions)), (
        State.AWAIT_COMMAND
    )


def _footprint(c: Candidate) -> float:
    """m^2 the candidate's points cover on the table (0 when unknown)."""
    return 0.0 if c.extent is None else float(c.extent[0] * c.extent[1])


def _move_one(
    m: DialogManager,
    member: Candidate,
    target: Candidate,
    name: str,
    actions: list[Action],
    then: Sequence[tuple[Sequence[float], float]] = (),
) -> str | None:
    """Pick `member` and put it on / in `target`, leaving room for those to follow (`then`:
    their positions and extents); None when it got there, else why not."""
    assert target.centroid is not None
    if member.centroid is None:
        return "I cannot tell where it is (no depth there)"
    m.robot.home()
    picked = m.robot.pick_at(member.centroid, m.extent(member))
    actions.append(m.acted("pick", picked, name, member.centroid))
    if not picked.ok:
        return wording.reason(picked)
    m.held_caption = name
    relation = m.robot.relation_at(target.centroid, m.extent(target))
    if relation not in (IN, ON):
        why = relation or "I cannot find where to put it any more"
        origin = m.moved.origin if m.moved is not None else member.centroid
        actions.append(m.acted("place", m.robot.put_down_at(origin or member.centroid)))
        m.held_caption = None if m.holding is None else name
        return why
    m.last_relation = relation
    placed = m.robot.place_at(target.centroid, m.extent(target), then)
    actions.append(m.acted("place", placed))
    if m.holding is None:
        m.held_caption = None
    if placed.ok:
        return None
    if m.holding is not None and m.moved is not None and m.moved.origin is not None:
        actions.append(m.acted("place", m.robot.put_down_at(m.moved.origin)))
        if m.holding is None:
            m.held_caption = None
    return wording.reason(placed)
