"""The handlers of taught names and "put it back" (rows of dialog.manager.TABLE).

"this is my mug"            -> name: the object shown (or held, or described) is "my mug"
"pick up my mug"            -> ground_named: the object the name follows is asked about
"that is not my mug"        -> unname
"put it back" / "undo that" -> put_back: the last object moved goes back where it was
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from dialog import wording
from dialog.names import Track, box_size, complete, locate, spoken
from dialog.parse import Utterance
from dialog.turns import Highlight, Reply, State, Step, Task

if TYPE_CHECKING:
    from dialog.manager import DialogManager

# m (x, y) from where an object was picked within which it is back where it was; farther, it
# was put down at the nearest free spot (`sim.skills.Robot.put_down`) and the robot says so.
BACK_WITHIN = 0.02


def _stay(m: DialogManager, say: str) -> Step:
    """`say`, and an open question asked again (the dialogue stays where it was)."""
    shown = m.shown
    if m.state.keeps_task and m.task is not None:
        return Reply(f"{say} {m.asked}".strip(), shown.highlight, None, shown.others,
                     None, shown.highlights), m.state  # fmt: skip
    return Reply(f"{say} {m.prompt()}", shown.highlight, None, shown.others), State.AWAIT_COMMAND


def name(m: DialogManager, u: Utterance) -> Step:
    """Teach `u.name` for the object described, or held, or shown ("this is my mug")."""
    assert u.name is not None
    m.ensure_loaded()
    state = m.state if m.state.keeps_task else State.AWAIT_COMMAND
    if u.target:
        result = m.grounder.query(u.target)
        found = result.target
        if found is None or found.centroid is None:
            return Reply(f"{wording.not_seen(u.target, result)} {m.prompt()}"), state
        key = complete(u.name, u.target, found.caption)
        object_id = m.robot.identify(found.centroid, m.extent(found))
        if object_id is None:
            return Reply(f"{wording.NOT_IDENTIFIED} {m.prompt()}"), state
        m.names.bind(key, Track(object_id, found.centroid, found.caption, box_size(found.box)))
        said = wording.in_their_words(found.caption, u.target)
        return Reply(wording.named(f"the {said}", spoken(key), m.prompt()),
                     Highlight.of(found)), state  # fmt: skip
    if m.holding is not None:
        key = complete(u.name, None, m.held_caption or "")
        m.names.bind(key, Track(m.holding, None, m.held_caption or ""))
        return _stay(m, wording.named("that", spoken(key)))
    shown = m.shown.highlight if not m.shown.highlights else None
    if shown is None or shown.centroid is None:
        return _stay(m, wording.which_to_name(spoken(complete(u.name, None, ""))))
    key = complete(u.name, None, shown.caption)
    object_id = m.robot.identify(shown.centroid)
    if object_id is None:
        return Reply(f"{wording.NOT_IDENTIFIED} {m.prompt()}"), state
    m.names.bind(key, Track(object_id, shown.centroid, shown.caption, box_size(shown.box)))
    return _stay(m, wording.named("that", spoken(key)))


def unname(m: DialogManager, u: Utterance) -> Step:
    """Take `u.name` back ("that is not my mug")."""
    assert u.name is not None
    key = u.name if " " in u.name else f"{u.name} one"
    if not m.names.forget(key):
        return _stay(m, wording.no_such_name(spoken(key)))
    return _stay(m, wording.forgot_name(spoken(key)))


def ground_named(m: DialogManager, task: Task) -> Step:
    """Ask about the object a taught name in `task.text` follows ("Do you mean your mug, the
    red mug left of the bowl?")."""
    found = m.names.use(task.text)
    assert found is not None
    key, track = found
    if m.holding is not None and m.holding == track.id:
        return Reply(wording.holding_named(spoken(key), m.prompt())), State.AWAIT_COMMAND
    result = m.grounder.query(track.caption or "the object")
    candidate = locate(track, result.candidates)
    if candidate is None:
        return Reply(wording.lost_named(spoken(key), m.prompt())), State.AWAIT_COMMAND
    named = Task(task.action, track.caption or task.text, [candidate.box],
                 then_place=task.then_place, members=task.members, of=task.of)  # fmt: skip
    return m.ask(named, candidate, [], result, wording.named_question(spoken(key)))


def unknown_name(m: DialogManager, text: str) -> str | None:
    """What to say when `text` uses a name nobody taught ("my mug"), None when it uses none."""
    if m.names.use(text) is not None:
        return None
    key = m.names.unknown(text)
    return None if key is None else wording.unknown_name(spoken(key), key)


def put_back(m: DialogManager, u: Utterance) -> Step:
    """Put the last object moved back where it was picked from (holding it: put it down
    there; else pick it where it was let go first)."""
    moved = m.moved
    if moved is None or moved.origin is None:
        return Reply(wording.nothing_moved(m.prompt())), State.AWAIT_COMMAND
    name = moved.caption or "object"
    actions = []
    if m.holding is None:
        if moved.now is None:
            return Reply(wording.lost_moved(name, m.prompt())), State.AWAIT_COMMAND
        m.robot.home()
        picked = m.robot.pick_at(moved.now)
        if picked.ok and picked.object_id != moved.object_id:  # took another: put it down again
            actions.append(m.acted("pick", picked, None, moved.now))
            m.acted("place", m.robot.put_down_at(picked.position or moved.now))
            return Reply(wording.not_back(name, "I could not reach it alone", m.prompt()),
                         actions=tuple(actions)), State.AWAIT_COMMAND  # fmt: skip
        origin = moved.origin
        actions.append(m.acted("pick", picked, name, moved.now))
        if not picked.ok:
            say = wording.not_back(name, wording.not_picked_again(picked), m.prompt())
            return Reply(say, actions=tuple(actions)), State.AWAIT_COMMAND
        m.moved.origin = origin  # type: ignore[union-attr]  # the pick above renewed it
    elif m.holding != moved.object_id:
        return Reply(wording.nothing_moved(m.prompt())), State.AWAIT_COMMAND
    assert m.moved is not None and m.moved.origin is not None
    origin = m.moved.origin
    result = m.robot.put_down_at(origin)
    actions.append(m.acted("place", result))
    if result.ok:
        m.held_caption = None
        m.moved = None
        off = 0.0 if result.position is None else math.dist(result.position[:2], origin[:2])
        if off > BACK_WITHIN:  # its spot is taken: put down at the nearest free one
            say = wording.back_near(name, off, m.prompt())
        else:
            say = wording.back(name, m.prompt())
        return Reply(say, actions=tuple(actions)), State.AWAIT_COMMAND
    if m.holding is None:
        m.held_caption = None
    say = wording.not_back(name, wording.reason(result), m.prompt())
    return Reply(say, actions=tuple(actions)), State.AWAIT_COMMAND
