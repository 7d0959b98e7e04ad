"""The dialogue manager: a small state machine over a grounder and a robot.

    manager = DialogManager(grounder, robot)     # dialog.protocols: DialogGrounder, DialogRobot
    manager.start().say                          # "What should I pick up?"
    manager.handle("pick up the red cup").say    # "Do you mean the red cup left of the bowl?"
    manager.handle("yes").action                 # Action("pick", ok=True, object_id=3)

As in the paper's user study (reference/seed-paper.tex, "Manipulator Experiments") the robot
points at its best guess and asks before it acts; "no" moves on to the next candidate by
likelihood, with the rejected ones excluded (INGRESS's `incorrect_idxs`, reference/grounding.md
§3). The question is the models' own description of the candidate (`DialogGrounder.ask`), and a
correction ("no, the one on the left") is grounded over the candidates of the description it
corrects, as INGRESS's `_reground_query` does.

Beyond one object per command (issue 31): sets ("put all the red blocks in the bowl",
`dialog.sets`), names people teach ("this is my mug", `dialog.beyond`, followed by
`dialog.names`), "put it back" (`dialog.beyond`) and questions about the table ("how many cups
are there?", `dialog.answers`).

The states and their transitions are one table, `TABLE`: (state, intent) -> handler, each
handler returning the reply and the next state. The command being resolved (`Task`) is set on
entering a confirmation (`ask`) and dropped on leaving it (`_guarded`, `State.keeps_task`);
what the robot says is worded in `dialog.wording`.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass

from dialog import answers, beyond, sets, wording
from dialog.errors import DialogError
from dialog.names import Moved, Names
from dialog.parse import Intent, Utterance, parse
from dialog.protocols import IN, ON, ActionResult, DialogGrounder, DialogRobot
from dialog.turns import (
    Action,
    Highlight,
    Reply,
    State,
    Step,
    Task,
    Turn,
    within,
)
from dialog.wording import in_their_words, not_seen
from grounding import Candidate, GroundingError, GroundingResult, check_length, clean_text

log = logging.getLogger(__name__)
__all__ = ["Action", "DialogConfig", "DialogManager", "Highlight", "State", "TABLE", "Turn"]


@dataclass(frozen=True)
class DialogConfig:
    """How the manager words and acts; the defaults are the embedded demo's.

    unsure_below: a `fit.score` below this makes it say it is unsure before asking; point: the
    arm points at each candidate it asks about before a pick (the paper's robot did)."""

    unsure_below: float = 0.5
    point: bool = True

    def __post_init__(self) -> None:
        if not 0.0 <= self.unsure_below <= 1.0:
            raise DialogError(f"unsure_below must be in [0, 1], got {self.unsure_below}.")


Handler = Callable[["DialogManager", Utterance], Step]


class DialogManager:
    """The dialogue over a grounder and a robot (see the module docstring). Never raises for user
    input: every failure is a Turn with an apology in `say`. Robot actions run synchronously
    inside `handle`."""

    def __init__(
        self,
        grounder: DialogGrounder,
        robot: DialogRobot,
        cfg: DialogConfig | None = None,
    ) -> None:
        self.grounder = grounder
        self.robot = robot
        self.cfg = cfg or DialogConfig()
        self._state = State.AWAIT_COMMAND
        self.task: Task | None = None
        self._loaded = False
        self.held_caption: str | None = None
        self.names = Names()  # names people taught, each following its object
        self.moved: Moved | None = None  # the last object picked, for "put it back"
        self.last_relation: str | None = None  # how the last place took its object (IN / ON)
        # What the last turn showed (the candidate, the others, a set): what "this" means.
        self.shown: Reply = Reply("")
        self.asked = ""  # the open question itself, to ask again after an aside
        self.questions = 0  # questions asked so far (for benchmarks)
        self.failures = 0  # steps that raised and were turned into an apology (for benchmarks)

    # --- public API ------------------------------------------------------------------------

    @property
    def state(self) -> State:
        return self._state

    @property
    def holding(self) -> int | None:
        """What the robot holds (read from it, so it is never out of date)."""
        return self.robot.holding

    @property
    def asking(self) -> Candidate | None:
        """The candidate the open question is about (set before the arm points at it)."""
        return self.task.current if self.task is not None else None

    @property
    def pending(self) -> bool:
        """Whether a yes/no question is open."""
        return self._state.confirming

    def named(self) -> dict[str, tuple[int, tuple[float, float, float] | None]]:
        """Each taught name, the robot's id of its object and where the dialogue believes it is
        (world metres; None while held or lost)."""
        return self.names.named()

    def start(self) -> Turn:
        """Look at the scene and say the opening line."""
        return self._guarded(lambda: (self._open(), State.AWAIT_COMMAND))

    def reset_scene(self) -> Turn:
        """After the world was replaced: look again and forget the command being resolved, the
        names taught and what was moved (they were of the old world's objects)."""
        self._loaded = False
        self.names = Names()
        self.moved = None
        return self._guarded(lambda: (self._open("I see a new scene. "), State.AWAIT_COMMAND))

    def handle(self, text: str) -> Turn:
        """One user input (typed, transcribed, or a button's "yes" / "no"), read as
        `clean_text` reads it; one over `check_length`'s cap is refused in one sentence and
        changes nothing."""
        text = clean_text(text)
        try:
            check_length(text, "that")
        except GroundingError as exc:  # one sentence, the turn not echoed: nothing changes
            shown = self.shown if self.pending else Reply("")
            return Turn(
                wording.sorry(exc), self._state, shown.highlight, None, self.holding,
                shown.others, None, shown.highlights, (), self.names.ids(),
            )  # fmt: skip
        return self._guarded(lambda: self._dispatch(parse(text)))

    def _dispatch(self, u: Utterance) -> Step:
        """The table's handler for the state and what was said (a confirmation without its
        task, which cannot happen, is answered as a command)."""
        state = self._state if self.task is not None else State.AWAIT_COMMAND
        return TABLE[state, u.intent](self, u)

    # --- awaiting a command (and done) -----------------------------------------------------

    def _pick_command(self, u: Utterance) -> Step:
        """Pick up `u.target`, then (a combined command) put it at `u.place`."""
        if self.holding is not None:
            return Reply(wording.already_holding(self.held(), self.prompt())), (State.AWAIT_COMMAND)
        if not u.target:
            return Reply(wording.ASK_PICK), State.AWAIT_COMMAND
        if u.many:
            return sets.command(self, u)
        return self.ground(Task("pick", u.target, [], then_place=u.place))

    def _place_command(self, u: Utterance, where: str | None) -> Step:
        """Put the held object at `where`."""
        if self.holding is None:
            return Reply(wording.NOT_HOLDING), State.AWAIT_COMMAND
        if not where:
            return Reply(wording.where_to_put(self.held())), State.AWAIT_COMMAND
        return self.ground(Task("place", where, []))

    def _place(self, u: Utterance) -> Step:
        return self._place_command(u, u.place)

    def _described(self, u: Utterance) -> Step:
        """Words that only describe an object: what to pick, or, holding one, where to put it."""
        if self.holding is None:
            return self._pick_command(u)
        return self._place_command(u, u.target)

    def _unasked(self, u: Utterance) -> Step:
        return Reply(wording.nothing_asked(self.prompt())), State.AWAIT_COMMAND

    def _nothing_to_cancel(self, u: Utterance) -> Step:
        return Reply(wording.nothing_to_cancel(self.prompt())), State.AWAIT_COMMAND

    def _bye(self, u: Utterance) -> Step:
        return Reply(wording.GOODBYE), State.DONE

    def _other(self, u: Utterance) -> Step:
        """Nothing said, or words that are no command."""
        if u.intent is Intent.EMPTY or not u.target:
            return Reply(wording.not_heard(self.prompt())), State.AWAIT_COMMAND
        return Reply(wording.not_understood(u.target, self.prompt())), State.AWAIT_COMMAND

    # --- confirming a pick or a place ------------------------------------------------------

    def _task_asked(self) -> tuple[Task, Candidate]:
        task = self.task
        assert task is not None and task.current is not None  # _dispatch checked
        return task, task.current

    def _yes(self, u: Utterance) -> Step:
        return self._execute(*self._task_asked())

    def _no(self, u: Utterance) -> Step:
        task, current = self._task_asked()
        more = sets.no_to_the_only_one(self, task, current) if task.few else None
        if more is not None:
            return more
        task.rejected.append(current.box)
        return self.next_candidate(task, self.grounder.query(task.text, exclude=task.rejected))

    def _correction(self, u: Utterance) -> Step:
        if not u.target:
            return self._ask_again(u)
        return self._correct(self._task_asked()[0], u.target)

    def _cancel(self, u: Utterance) -> Step:
        self.robot.home()
        return Reply(wording.stopped(self.prompt())), State.AWAIT_COMMAND

    def _new_command(self, u: Utterance) -> Step:
        """A new command (or goodbye) in place of an answer: the open question is dropped."""
        return TABLE[State.AWAIT_COMMAND, u.intent](self, u)

    def _ask_again(self, u: Utterance) -> Step:
        if self._state is State.CONFIRM_SET:
            return sets.ask_again(self, u)
        task, current = self._task_asked()
        question = self.question_text(current, task.text)
        return Reply(wording.answer_please(question), Highlight.of(current)), self._state

    # --- grounding and questions -----------------------------------------------------------

    def ground(self, task: Task) -> Step:
        """Ground a new command's words and ask about the best candidate; a taught name ("my
        mug") is the object it names (`dialog.beyond.ground_named`)."""
        self.ensure_loaded()
        if self.names.use(task.text) is not None:
            return beyond.ground_named(self, task)
        unknown = beyond.unknown_name(self, task.text)
        if unknown is not None:
            return Reply(f"{unknown} {self.prompt()}"), State.AWAIT_COMMAND
        result = self.grounder.query(task.text)
        if result.target is None:
            return Reply(
                f"{not_seen(task.text, result)} {self.prompt()}", grounding=result
            ), State.AWAIT_COMMAND
        task.relevant = [c.box for c in result.candidates if c.relevant]
        return self.next_candidate(task, result)

    def next_candidate(self, task: Task, result: GroundingResult) -> Step:
        """Ask about the best remaining relevant candidate of `result`, or say none is left."""
        task.result = result
        left = [
            c for c in result.candidates
            if within(c.box, task.relevant) and not within(c.box, task.rejected)
        ]  # fmt: skip
        if not left:
            self.robot.home()
            return Reply(
                wording.no_other_candidate(task.text, len(task.rejected)), grounding=result
            ), State.AWAIT_COMMAND
        return self.ask(task, left[0], left[1:], result)

    def ask(
        self, task: Task, best: Candidate, rest: list[Candidate], result: GroundingResult,
        question: str | None = None,
    ) -> Step:  # fmt: skip
        """Enter the confirmation of `task` about `best`: the task is set, the arm points at it
        (before a pick), and the question is asked (the models' own, unless `question`)."""
        task.current = best
        self.task = task
        if self.cfg.point and best.centroid is not None and task.action == "pick":
            # Before grasping, as the paper's robot did (reference/seed-paper.tex, "Manipulator
            # Experiments"); not while holding: a place begun from the pointing pose failed
            # three times as often (66.7 vs 87.5 % of dialogues, app/bench/dialog.py).
            self.robot.point_at(best.centroid, self.extent(best))
        self.questions += 1
        if question is None:  # the models' question, and how sure they are of the answer
            question = self.question_text(best, task.text)
            if result.fit.score < self.cfg.unsure_below:
                question = wording.unsure(question)
        self.asked = question
        others = tuple(Highlight.of(c) for c in rest)
        state = State.CONFIRM_PICK if task.action == "pick" else State.CONFIRM_PLACE
        return Reply(question, Highlight.of(best), None, others, result), state

    def _correct(self, task: Task, text: str) -> Step:
        """Ground a correction in place of yes / no, the current candidate rejected: words that
        lean on the previous description ("the other one", "the bigger one", "the one on the
        left") over that description's remaining candidates; others over the whole scene."""
        assert task.current is not None
        rejected = [*task.rejected, task.current.box]
        scene = [c.box for c in task.result.candidates] if task.result else []
        kept = [b for b in task.relevant if not within(b, rejected)]
        exclude = list(rejected)
        if re.search(r"\b(one|ones|other|it)\b", text) and kept:
            exclude += [b for b in scene if not within(b, kept)]
        result = self.grounder.query(text, exclude=exclude)
        if result.target is None:
            task.rejected = rejected
            lead = f"{not_seen(text, result)} "
            reply, state = self.next_candidate(
                task, self.grounder.query(task.text, exclude=rejected)
            )
            return Reply(lead + reply.say, reply.highlight, None, reply.others, result), state
        relevant = [c.box for c in result.candidates if c.relevant]
        corrected = Task(
            task.action, text, relevant, rejected, then_place=task.then_place,
            members=task.members, count=task.count, of=task.of,
        )  # fmt: skip
        return self.next_candidate(corrected, result)

    def question_text(self, candidate: Candidate, said: str) -> str:
        """The models' question about a candidate (`DialogGrounder.ask`), in the words the
        person used for its category (`said`)."""
        return in_their_words(self.grounder.ask(candidate.index).text, said)

    # --- acting ----------------------------------------------------------------------------

    def _execute(self, task: Task, target: Candidate) -> Step:
        """The person said yes: pick it, or put the held object on / in it (or, a set's place,
        each of the set in turn)."""
        if task.members is not None:
            return sets.place_all(self, task, target)
        shown = Highlight.of(target)
        name = in_their_words(target.caption, task.text)
        if target.centroid is None:
            return Reply(wording.no_depth(name, self.prompt()), shown), State.AWAIT_COMMAND
        extent = self.extent(target)
        if task.action == "pick":
            if self.cfg.point:
                self.robot.home()  # pick from home, as the skills are benchmarked
            result = self.robot.pick_at(target.centroid, extent)
            action = self.acted("pick", result, name, target.centroid)
            if not result.ok:
                say = wording.not_grasped(wording.reason(result), self.prompt())
                return Reply(say, shown, action), State.AWAIT_COMMAND
            self.held_caption = name
            if task.then_place:
                reply, state = self.ground(Task("place", task.then_place, []))
                say = wording.have_it(name, reply.say)
                return Reply(say, reply.highlight, action, reply.others, reply.grounding), state
            return Reply(wording.picked_up(name), shown, action), State.AWAIT_COMMAND
        relation = self.robot.relation_at(target.centroid, extent)
        if relation not in (IN, ON):
            why = relation or "I cannot find it any more"
            return Reply(
                wording.cannot_put(self.held(), why, self.prompt()), shown
            ), State.AWAIT_COMMAND
        held = self.held()
        result = self.robot.place_at(target.centroid, extent)
        action = self.acted("place", result)
        if result.ok:
            self.held_caption = None
            return Reply(
                wording.placed(held, relation, name, self.prompt()), shown, action
            ), State.AWAIT_COMMAND
        if self.holding is None:
            self.held_caption = None
        say = wording.not_placed(relation, name, wording.reason(result), self.prompt())
        return Reply(say, shown, action), State.AWAIT_COMMAND

    # --- helpers ---------------------------------------------------------------------------

    def _guarded(self, step: Callable[[], Step]) -> Turn:
        """Run a step; any failure becomes an apology and the dialogue goes on. Leaving the
        confirmations drops the task."""
        try:
            reply, state = step()
        except GroundingError as exc:  # words the grounder cannot take (over 200 of them)
            reply, state = Reply(wording.sorry(exc, self.prompt())), State.AWAIT_COMMAND
        except Exception as exc:  # noqa: BLE001 - the manager never raises for user input
            log.exception("dialogue step failed")
            self.failures += 1
            reply = Reply(wording.went_wrong(exc, self.prompt()))
            state = State.AWAIT_COMMAND
        if not state.keeps_task:
            self.task = None
        self._state = state
        self.shown = reply  # what is on screen now: what "this" means next
        action = reply.action or (reply.actions[-1] if reply.actions else None)
        return Turn(
            reply.say, state, reply.highlight, action, self.holding, reply.others,
            reply.grounding, reply.highlights, reply.actions, self.names.ids(),
        )  # fmt: skip

    def _open(self, lead: str = "") -> Reply:
        self.ensure_loaded()
        return Reply(lead + self.prompt())

    def ensure_loaded(self) -> None:
        if not self._loaded:
            self.reload()

    def reload(self) -> None:
        """Capture the scene again (objects moved) and let the grounder embed it; taught names
        follow their objects into the new frame (`Names.seen`)."""
        self._loaded = False
        self.shown = Reply("")  # what was shown is of the old frame
        self.grounder.load(self.robot.capture())
        self._loaded = True
        if self.names.ids():
            self.names.seen(self.grounder.query("the object").candidates)

    def acted(
        self, kind: str, result: ActionResult, caption: str | None = None,
        at: tuple[float, float, float] | None = None,
    ) -> Action:  # fmt: skip
        """After a robot action ("pick", or "place" for any release): what the dialogue knows
        of where objects went (the names, "put it back"), the scene captured again, and the
        turn's Action. `caption`, `at`: a pick's object in words and where it was grounded."""
        if kind == "pick" and result.ok and result.object_id is not None:
            origin = result.position or at
            self.moved = Moved(result.object_id, origin, caption)
            self.names.picked(result.object_id)
        elif kind == "place" and result.object_id is not None:
            if self.moved is not None and self.moved.object_id == result.object_id:
                self.moved.now = result.position
            self.names.released(result.object_id, result.position)
        self.reload()
        picked = kind == "pick"
        return Action(kind, result.ok, result.object_id if result.ok or not picked else None)

    def _questioned(self, u: Utterance) -> Step:
        """A question about the table (`dialog.answers`): the arm does not move, and a question
        of the robot's own that was open is asked again (its highlight kept, as "yes" means
        it), else it shows what the answer is about."""
        self.ensure_loaded()
        answer = answers.ANSWERS[u.intent](self, u)
        if self._state.keeps_task and self.task is not None:
            shown = self.shown
            say = f"{answer.say} {self.asked}".strip()
            return Reply(say, shown.highlight, None, shown.others, answer.grounding,
                         shown.highlights), self._state  # fmt: skip
        return Reply(f"{answer.say} {self.prompt()}", answer.highlight, None, answer.others,
                     answer.grounding, answer.highlights), State.AWAIT_COMMAND  # fmt: skip

    def prompt(self, examples: bool = False) -> str:
        return wording.prompt(self.held() if self.holding is not None else None, examples)

    def held(self) -> str:
        return wording.held_name(self.held_caption)

    @staticmethod
    def extent(candidate: Candidate) -> float:
        """Metres beyond an object's footprint that still count as the candidate: half the
        narrow side of its points' box (Candidate.extent), 0 when unknown."""
        extent = candidate.extent
        return 0.0 if extent is None else 0.5 * float(min(extent[0], extent[1]))


M = DialogManager
# Said in any state, as a command would be: a name, "put it back", a question about the table.
_ANYWHERE: dict[Intent, Handler] = {
    Intent.NAME: beyond.name,
    Intent.UNNAME: beyond.unname,
    Intent.PUT_BACK: beyond.put_back,
    **{intent: M._questioned for intent in Intent if intent.question},
}
_COMMAND: dict[Intent, Handler] = {
    Intent.PICK: M._pick_command,
    Intent.PICK_PLACE: M._pick_command,
    Intent.PLACE: M._place,
    Intent.CORRECTION: M._described,
    Intent.YES: M._unasked,
    Intent.NO: M._unasked,
    Intent.CANCEL: M._nothing_to_cancel,
    Intent.BYE: M._bye,
    Intent.EMPTY: M._other,
    Intent.OTHER: M._other,
    **_ANYWHERE,
}
_CONFIRM: dict[Intent, Handler] = {
    Intent.YES: M._yes,
    Intent.NO: M._no,
    Intent.CORRECTION: M._correction,
    Intent.CANCEL: M._cancel,
    Intent.PICK: M._new_command,
    Intent.PICK_PLACE: M._new_command,
    Intent.PLACE: M._new_command,
    Intent.BYE: M._new_command,
    Intent.EMPTY: M._ask_again,
    Intent.OTHER: M._ask_again,
    **_ANYWHERE,
}
# "Do you mean these three red blocks?": yes, no, or which of them.
_CONFIRM_SET: dict[Intent, Handler] = {
    **_CONFIRM,
    Intent.YES: sets.yes,
    Intent.NO: sets.no,
    Intent.CORRECTION: sets.correction,
}
# The set confirmed, "Where should I put them?": a place, or a description of one.
_AWAIT_SET_PLACE: dict[Intent, Handler] = {
    **_CONFIRM,
    Intent.YES: sets.where_again,
    Intent.NO: sets.where_again,
    Intent.PLACE: sets.place_command,
    Intent.CORRECTION: sets.place_command,
    Intent.EMPTY: sets.where_again,
    Intent.OTHER: sets.where_again,
}
# The dialogue, (state, intent) -> handler; DONE answers as AWAIT_COMMAND does.
TABLE: dict[tuple[State, Intent], Handler] = {
    (state, intent): handler
    for state, rows in (
        (State.AWAIT_COMMAND, _COMMAND),
        (State.CONFIRM_PICK, _CONFIRM),
        (State.CONFIRM_PLACE, _CONFIRM),
        (State.CONFIRM_SET, _CONFIRM_SET),
        (State.AWAIT_SET_PLACE, _AWAIT_SET_PLACE),
        (State.DONE, _COMMAND),
    )
    for intent, handler in rows.items()
}
del M
