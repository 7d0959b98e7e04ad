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

The states and their transitions are one table, `TABLE`: (state, intent) -> handler, each
handler returning the reply and the next state. The command being resolved (`_Task`) is set on
entering a confirmation (`_ask`) and dropped on leaving it (`_guarded`); what the robot says is
worded in `dialog.wording`.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from dialog import wording
from dialog.errors import DialogError
from dialog.parse import Intent, Utterance, parse
from dialog.protocols import IN, ON, DialogGrounder, DialogRobot
from dialog.wording import in_their_words, not_seen
from grounding import (
    Candidate,
    GroundingError,
    GroundingResult,
    box_iou,
    check_length,
    clean_text,
    place_json,
)

log = logging.getLogger(__name__)

Box = tuple[float, float, float, float]


class State(Enum):
    """Where the dialogue is: awaiting a command, confirming the object to pick or the place to
    put the held one, or done (the person said goodbye; a new command starts again)."""

    AWAIT_COMMAND = "await_command"
    CONFIRM_PICK = "confirm_pick"
    CONFIRM_PLACE = "confirm_place"
    DONE = "done"

    @property
    def confirming(self) -> bool:
        """Whether a yes/no question about a candidate is open."""
        return self in (State.CONFIRM_PICK, State.CONFIRM_PLACE)

    @property
    def contract(self) -> str:
        """The state as CONTRACT.md's JSON names it: either confirmation is "await_confirm"."""
        return "await_confirm" if self.confirming else self.value


@dataclass(frozen=True)
class Highlight:
    """A candidate on screen: box XYXY pixels, centroid world metres (None without depth) and
    stage 1's caption."""

    box: Box
    centroid: tuple[float, float, float] | None
    caption: str

    @classmethod
    def of(cls, candidate: Candidate) -> Highlight:
        return cls(candidate.box, candidate.centroid, candidate.caption)

    def to_json(self) -> dict[str, Any]:
        return {**place_json(self.box, self.centroid), "caption": self.caption}


@dataclass(frozen=True)
class Action:
    """A robot action of a turn: type "pick" or "place", whether it succeeded, and the simulator
    id of the object the gripper actually took or let go of (None when none)."""

    type: str
    ok: bool
    object_id: int | None

    def to_json(self) -> dict[str, Any]:
        return {"type": self.type, "ok": bool(self.ok), "object_id": self.object_id}


@dataclass(frozen=True)
class Turn:
    """The robot's side of one turn: what it says, the state it is now in, the candidate it
    highlights (and the other relevant ones), the action it took, and what it now holds (a
    simulator id, None when empty). grounding: the last query's result (for plots)."""

    say: str
    state: State
    highlight: Highlight | None
    action: Action | None
    holding: int | None
    others: tuple[Highlight, ...] = ()
    grounding: GroundingResult | None = None

    def to_json(self) -> dict[str, Any]:
        """The `refground dialog --jsonl` line of CONTRACT.md."""
        return {
            "say": self.say,
            "state": self.state.contract,
            "highlight": None if self.highlight is None else self.highlight.to_json(),
            "action": None if self.action is None else self.action.to_json(),
            "holding": self.holding,
        }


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


@dataclass
class _Task:
    """One command being resolved: the action, the words grounded, the candidates they made
    relevant, the ones the person rejected, the one asked about (and the query that ranked it),
    and for a combined command where to put the object afterwards. Whether the place is "in"
    or "on" is the target's to say (DialogRobot.relation_at), not the preposition said."""

    action: str  # "pick" | "place"
    text: str
    relevant: list[Box]
    rejected: list[Box] = field(default_factory=list)
    current: Candidate | None = None
    result: GroundingResult | None = None
    then_place: str | None = None


@dataclass(frozen=True)
class _Reply:
    """What a handler says and shows; it returns it with the next state."""

    say: str
    highlight: Highlight | None = None
    action: Action | None = None
    others: tuple[Highlight, ...] = ()
    grounding: GroundingResult | None = None


def _same(a: Sequence[float], b: Sequence[float], iou: float = 0.5) -> bool:
    """Whether two XYXY boxes are the same object (IoU above RefCOCO's 0.5)."""
    return float(box_iou(np.array([a], float), np.array([b], float))[0, 0]) > iou


def _in(box: Sequence[float], boxes: Sequence[Sequence[float]]) -> bool:
    return any(_same(box, b) for b in boxes)


Step = tuple[_Reply, State]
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
        self._task: _Task | None = None
        self._loaded = False
        self._held_caption: str | None = None
        # What the last turn showed while it awaits an answer (the candidate, the set's others).
        self._shown: tuple[Highlight | None, tuple[Highlight, ...]] = (None, ())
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
        return self._task.current if self._task is not None else None

    @property
    def pending(self) -> bool:
        """Whether a yes/no question is open."""
        return self._state.confirming

    def start(self) -> Turn:
        """Look at the scene and say the opening line."""
        return self._guarded(lambda: (self._open(), State.AWAIT_COMMAND))

    def reset_scene(self) -> Turn:
        """After the world was replaced: look again and forget the command being resolved."""
        self._loaded = False
        return self._guarded(lambda: (self._open("I see a new scene. "), State.AWAIT_COMMAND))

    def handle(self, text: str) -> Turn:
        """One user input (typed, transcribed, or a button's "yes" / "no"), read as
        `clean_text` reads it; one over `check_length`'s cap is refused in one sentence and
        changes nothing."""
        text = clean_text(text)
        try:
            check_length(text, "that")
        except GroundingError as exc:  # one sentence, the turn not echoed: nothing changes
            highlight, others = self._shown if self.pending else (None, ())
            return Turn(wording.sorry(exc), self._state, highlight, None, self.holding, others)
        return self._guarded(lambda: self._dispatch(parse(text)))

    def _dispatch(self, u: Utterance) -> Step:
        """The table's handler for the state and what was said (a confirmation without its
        task, which cannot happen, is answered as a command)."""
        state = self._state if self.asking is not None else State.AWAIT_COMMAND
        return TABLE[state, u.intent](self, u)

    # --- awaiting a command (and done) -----------------------------------------------------

    def _pick_command(self, u: Utterance) -> Step:
        """Pick up `u.target`, then (a combined command) put it at `u.place`."""
        if self.holding is not None:
            return _Reply(wording.already_holding(self._held(), self._prompt())), (
                State.AWAIT_COMMAND
            )
        if not u.target:
            return _Reply(wording.ASK_PICK), State.AWAIT_COMMAND
        return self._ground(_Task("pick", u.target, [], then_place=u.place))

    def _place_command(self, u: Utterance, where: str | None) -> Step:
        """Put the held object at `where`."""
        if self.holding is None:
            return _Reply(wording.NOT_HOLDING), State.AWAIT_COMMAND
        if not where:
            return _Reply(wording.where_to_put(self._held())), State.AWAIT_COMMAND
        return self._ground(_Task("place", where, []))

    def _place(self, u: Utterance) -> Step:
        return self._place_command(u, u.place)

    def _described(self, u: Utterance) -> Step:
        """Words that only describe an object: what to pick, or, holding one, where to put it."""
        if self.holding is None:
            return self._pick_command(u)
        return self._place_command(u, u.target)

    def _unasked(self, u: Utterance) -> Step:
        return _Reply(wording.nothing_asked(self._prompt())), State.AWAIT_COMMAND

    def _nothing_to_cancel(self, u: Utterance) -> Step:
        return _Reply(wording.nothing_to_cancel(self._prompt())), State.AWAIT_COMMAND

    def _bye(self, u: Utterance) -> Step:
        return _Reply(wording.GOODBYE), State.DONE

    def _other(self, u: Utterance) -> Step:
        """Nothing said, or words that are no command."""
        if u.intent is Intent.EMPTY or not u.target:
            return _Reply(wording.not_heard(self._prompt())), State.AWAIT_COMMAND
        return _Reply(wording.not_understood(u.target, self._prompt(True))), State.AWAIT_COMMAND

    # --- confirming a pick or a place ------------------------------------------------------

    def _task_asked(self) -> tuple[_Task, Candidate]:
        task = self._task
        assert task is not None and task.current is not None  # _dispatch checked
        return task, task.current

    def _yes(self, u: Utterance) -> Step:
        return self._execute(*self._task_asked())

    def _no(self, u: Utterance) -> Step:
        task, current = self._task_asked()
        task.rejected.append(current.box)
        return self._next(task, self.grounder.query(task.text, exclude=task.rejected))

    def _correction(self, u: Utterance) -> Step:
        if not u.target:
            return self._ask_again(u)
        return self._correct(self._task_asked()[0], u.target)

    def _cancel(self, u: Utterance) -> Step:
        self.robot.home()
        return _Reply(wording.stopped(self._prompt())), State.AWAIT_COMMAND

    def _new_command(self, u: Utterance) -> Step:
        """A new command (or goodbye) in place of an answer: the open question is dropped."""
        return TABLE[State.AWAIT_COMMAND, u.intent](self, u)

    def _ask_again(self, u: Utterance) -> Step:
        task, current = self._task_asked()
        question = self._question_text(current, task.text)
        return _Reply(wording.answer_please(question), Highlight.of(current)), self._state

    # --- grounding and questions -----------------------------------------------------------

    def _ground(self, task: _Task) -> Step:
        """Ground a new command's words and ask about the best candidate."""
        self._ensure_loaded()
        result = self.grounder.query(task.text)
        if result.target is None:
            return _Reply(
                f"{not_seen(task.text, result)} {self._prompt()}", grounding=result
            ), State.AWAIT_COMMAND
        task.relevant = [c.box for c in result.candidates if c.relevant]
        return self._next(task, result)

    def _next(self, task: _Task, result: GroundingResult) -> Step:
        """Ask about the best remaining relevant candidate of `result`, or say none is left."""
        task.result = result
        left = [
            c for c in result.candidates
            if _in(c.box, task.relevant) and not _in(c.box, task.rejected)
        ]  # fmt: skip
        if not left:
            self.robot.home()
            return _Reply(
                wording.no_other_candidate(task.text, len(task.rejected)), grounding=result
            ), State.AWAIT_COMMAND
        return self._ask(task, left[0], left[1:], result)

    def _ask(
        self, task: _Task, best: Candidate, rest: list[Candidate], result: GroundingResult
    ) -> Step:
        """Enter the confirmation of `task` about `best`: the task is set, the arm points at it
        (before a pick), and the question is asked."""
        task.current = best
        self._task = task
        if self.cfg.point and best.centroid is not None and self.holding is None:
            # Before grasping, as the paper's robot did (reference/seed-paper.tex, "Manipulator
            # Experiments"); not while holding: a place begun from the pointing pose failed
            # three times as often (66.7 vs 87.5 % of dialogues, app/bench/dialog.py).
            self.robot.point_at(best.centroid, self._extent(best))
        self.questions += 1
        question = self._question_text(best, task.text)
        if result.fit.score < self.cfg.unsure_below:
            question = wording.unsure(question)
        others = tuple(Highlight.of(c) for c in rest)
        state = State.CONFIRM_PICK if task.action == "pick" else State.CONFIRM_PLACE
        return _Reply(question, Highlight.of(best), None, others, result), state

    def _correct(self, task: _Task, text: str) -> Step:
        """Ground a correction in place of yes / no, the current candidate rejected: words that
        lean on the previous description ("the other one", "the bigger one", "the one on the
        left") over that description's remaining candidates; others over the whole scene."""
        assert task.current is not None
        rejected = [*task.rejected, task.current.box]
        scene = [c.box for c in task.result.candidates] if task.result else []
        kept = [b for b in task.relevant if not _in(b, rejected)]
        exclude = list(rejected)
        if re.search(r"\b(one|ones|other|it)\b", text) and kept:
            exclude += [b for b in scene if not _in(b, kept)]
        result = self.grounder.query(text, exclude=exclude)
        if result.target is None:
            task.rejected = rejected
            lead = f"{not_seen(text, result)} "
            reply, state = self._next(task, self.grounder.query(task.text, exclude=rejected))
            return _Reply(lead + reply.say, reply.highlight, None, reply.others, result), state
        relevant = [c.box for c in result.candidates if c.relevant]
        corrected = _Task(task.action, text, relevant, rejected, then_place=task.then_place)
        return self._next(corrected, result)

    def _question_text(self, candidate: Candidate, said: str) -> str:
        """The models' question about a candidate (`DialogGrounder.ask`), in the words the
        person used for its category (`said`)."""
        return in_their_words(self.grounder.ask(candidate.index).text, said)

    # --- acting ----------------------------------------------------------------------------

    def _execute(self, task: _Task, target: Candidate) -> Step:
        """The person said yes: pick it, or put the held object on / in it."""
        shown = Highlight.of(target)
        name = in_their_words(target.caption, task.text)
        if target.centroid is None:
            return _Reply(wording.no_depth(name, self._prompt()), shown), State.AWAIT_COMMAND
        extent = self._extent(target)
        if task.action == "pick":
            if self.cfg.point:
                self.robot.home()  # pick from home, as the skills are benchmarked
            result = self.robot.pick_at(target.centroid, extent)
            self._reload()
            action = Action("pick", result.ok, result.object_id if result.ok else None)
            if not result.ok:
                say = wording.not_grasped(wording.reason(result), self._prompt())
                return _Reply(say, shown, action), State.AWAIT_COMMAND
            self._held_caption = name
            if task.then_place:
                reply, state = self._ground(_Task("place", task.then_place, []))
                say = wording.have_it(name, reply.say)
                return _Reply(say, reply.highlight, action, reply.others, reply.grounding), state
            return _Reply(wording.picked_up(name), shown, action), State.AWAIT_COMMAND
        relation = self.robot.relation_at(target.centroid, extent)
        if relation not in (IN, ON):
            why = relation or "I cannot find it any more"
            return _Reply(
                wording.cannot_put(self._held(), why, self._prompt()), shown
            ), State.AWAIT_COMMAND
        held = self._held()
        result = self.robot.place_at(target.centroid, extent)
        self._reload()
        action = Action("place", result.ok, result.object_id)
        if result.ok:
            self._held_caption = None
            return _Reply(
                wording.placed(held, relation, name, self._prompt()), shown, action
            ), State.AWAIT_COMMAND
        if self.holding is None:
            self._held_caption = None
        say = wording.not_placed(relation, name, wording.reason(result), self._prompt())
        return _Reply(say, shown, action), State.AWAIT_COMMAND

    # --- helpers ---------------------------------------------------------------------------

    def _guarded(self, step: Callable[[], Step]) -> Turn:
        """Run a step; any failure becomes an apology and the dialogue goes on. Leaving the
        confirmations drops the task."""
        try:
            reply, state = step()
        except GroundingError as exc:  # words the grounder cannot take (over 200 of them)
            reply, state = _Reply(wording.sorry(exc, self._prompt())), State.AWAIT_COMMAND
        except Exception as exc:  # noqa: BLE001 - the manager never raises for user input
            log.exception("dialogue step failed")
            self.failures += 1
            reply = _Reply(wording.went_wrong(exc, self._prompt()))
            state = State.AWAIT_COMMAND
        if not state.confirming:
            self._task = None
        self._state = state
        self._shown = (reply.highlight, reply.others)
        return Turn(
            reply.say, state, reply.highlight, reply.action, self.holding, reply.others,
            reply.grounding,
        )  # fmt: skip

    def _open(self, lead: str = "") -> _Reply:
        self._ensure_loaded()
        return _Reply(lead + self._prompt())

    def _ensure_loaded(self) -> None:
        if not self._loaded:
            self._reload()

    def _reload(self) -> None:
        """Capture the scene again (objects moved) and let the grounder embed it."""
        self._loaded = False
        self.grounder.load(self.robot.capture())
        self._loaded = True

    def _prompt(self, examples: bool = False) -> str:
        return wording.prompt(self._held() if self.holding is not None else None, examples)

    def _held(self) -> str:
        return wording.held_name(self._held_caption)

    @staticmethod
    def _extent(candidate: Candidate) -> float:
        """Metres beyond an object's footprint that still count as the candidate: half the
        narrow side of its points' box (Candidate.extent), 0 when unknown."""
        extent = candidate.extent
        return 0.0 if extent is None else 0.5 * float(min(extent[0], extent[1]))


M = DialogManager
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
}
# The dialogue, (state, intent) -> handler; DONE answers as AWAIT_COMMAND does.
TABLE: dict[tuple[State, Intent], Handler] = {
    (state, intent): handler
    for state, rows in (
        (State.AWAIT_COMMAND, _COMMAND),
        (State.CONFIRM_PICK, _CONFIRM),
        (State.CONFIRM_PLACE, _CONFIRM),
        (State.DONE, _COMMAND),
    )
    for intent, handler in rows.items()
}
del M
