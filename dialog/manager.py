"""The dialogue manager: a small state machine over a grounder and a robot.

    manager = DialogManager(grounder, robot)     # dialog.protocols: DialogGrounder, DialogRobot
    manager.start().say                          # "What should I pick up?"
    manager.handle("pick up the red cup").say    # "Do you mean the red cup left of the bowl?"
    manager.handle("yes").action                 # Action("pick", ok=True, object_id=3)

As in the paper's user study (reference/seed-paper.tex, "Manipulator Experiments") the robot
points at its best guess and asks before it acts; "no" moves on to the next candidate by
likelihood, with the rejected ones excluded (INGRESS's `incorrect_idxs`, reference/grounding.md
§3). The question is the models' own description of the candidate (grounding.questions), and a
correction ("no, the one on the left") is grounded over the candidates of the description it
corrects, as INGRESS's `_reground_query` does.

States and what moves between them (one handler per state, `_HANDLERS`):

    AWAIT_COMMAND --pick/place command, something fits--> AWAIT_CONFIRM (asks about the best)
    AWAIT_COMMAND --nothing fits / holding nothing / nonsense--> AWAIT_COMMAND (says why)
    AWAIT_CONFIRM --yes--> acts, scene captured again --> AWAIT_COMMAND, or AWAIT_CONFIRM when
                           a combined command goes on to ask where to put it
    AWAIT_CONFIRM --no / correction--> AWAIT_CONFIRM (the next candidate) or, when none is
                           left, AWAIT_COMMAND ("say it another way")
    AWAIT_CONFIRM --cancel--> AWAIT_COMMAND;  any state --bye--> DONE
    AWAIT_CONFIRM --a new command--> as AWAIT_COMMAND;  --anything else--> asks for yes or no
    DONE --a command--> as AWAIT_COMMAND
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from dialog.errors import DialogError
from dialog.parse import Intent, Utterance, normalise, parse
from dialog.protocols import IN, ON, ActionResult, DialogGrounder, DialogRobot
from grounding import (
    CATEGORY_NAMES,
    Candidate,
    GroundingError,
    GroundingResult,
    box_iou,
    check_length,
    clean_text,
    place_json,
    tokenize,
)

log = logging.getLogger(__name__)

Box = tuple[float, float, float, float]


class State(Enum):
    """Where the dialogue is."""

    AWAIT_COMMAND = "await_command"
    AWAIT_CONFIRM = "await_confirm"
    DONE = "done"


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
            "state": self.state.value,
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
    """What a handler returns besides the next state."""

    say: str
    highlight: Highlight | None = None
    action: Action | None = None
    others: tuple[Highlight, ...] = ()
    grounding: GroundingResult | None = None


EXAMPLES = "for example 'pick up the red cup' or 'put it in the bowl'"
# Words that end a noun phrase when naming what is missing ("the cup left of the bowl").
_PHRASE_BREAK = {
    "the", "a", "an", "of", "to", "left", "right", "next", "near", "behind", "in", "on", "front",
    "back", "which", "that", "is", "with", "by", "beside", "close", "from", "far", "side", "your",
    "me", "and", "or", "it", "one", "at", "top", "under", "over", "than", "most", "very",
}  # fmt: skip
_NUMBERS = {"two", "three", "four", "five", "both", "all"}


def _same(a: Sequence[float], b: Sequence[float], iou: float = 0.5) -> bool:
    """Whether two XYXY boxes are the same object (IoU above RefCOCO's 0.5)."""
    return float(box_iou(np.array([a], float), np.array([b], float))[0, 0]) > iou


def _in(box: Sequence[float], boxes: Sequence[Sequence[float]]) -> bool:
    return any(_same(box, b) for b in boxes)


def missing(text: str, unsupported: Sequence[str]) -> str:
    """What to say is not there: the noun phrases of `text` around its unsupported words ("a
    yellow cup"), or the whole description when no word is named."""
    words = normalise(text).split()
    phrases: list[str] = []
    for word in unsupported:
        w = normalise(word)
        if w not in words:
            continue
        i = words.index(w)
        start, end = i, i + 1
        while start > 0 and w not in _NUMBERS and words[start - 1] not in _PHRASE_BREAK:
            start -= 1
        while end < len(words) and words[end] not in _PHRASE_BREAK:
            end += 1
        # "two bowls" takes no article; "the red cup" does.
        phrase = " ".join(words[start:end]) if w in _NUMBERS else _an(" ".join(words[start:end]))
        if phrase not in phrases:
            phrases.append(phrase)
    if not phrases:
        rest = re.sub(r"^(the|a|an|that|this) ", "", " ".join(words))
        phrases = [_an(rest) if rest else "anything like that"]
    return " or ".join(phrases)


def not_seen(text: str, result: GroundingResult) -> str:
    """The sentence for a `text` nothing fits: what is `missing`, or, with nothing on the
    table at all (no proposal), that."""
    if not result.candidates:
        return "I don't see anything on the table."
    return f"I don't see {missing(text, result.fit.unsupported)}."


def in_their_words(question: str, said: str) -> str:
    """`question` with each category's names replaced by the one the person used for it, else
    by its plain name ("the yellow cube" -> "the yellow block" after "pick up the yellow
    block"; "the purple package" -> "the purple box"): the captioner picks among synonyms as
    its training drew them, and people expect to hear their own word back."""
    said = " ".join(tokenize(said))  # the modal "can" read as "could"
    for names in CATEGORY_NAMES.values():
        longest_first = sorted(names, key=len, reverse=True)
        said_as = (n for n in longest_first if re.search(rf"\b{n}(e?s)?\b", said))
        theirs = next(said_as, names[0])
        for name in longest_first:
            if name not in theirs:
                question = re.sub(rf"\b{name}\b", theirs, question)
    return question


def _an(phrase: str) -> str:
    return f"{'an' if phrase[0] in 'aeiou' else 'a'} {phrase}"


def _reason(result: ActionResult) -> str:
    return (result.reason or "I don't know why").rstrip(".")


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
        return self._state is State.AWAIT_CONFIRM

    def start(self) -> Turn:
        """Look at the scene and say the opening line."""
        return self._guarded(lambda: (self._open(), State.AWAIT_COMMAND))

    def reset_scene(self) -> Turn:
        """After the world was replaced: look again and forget the command being resolved."""
        self._loaded = False
        self._task = None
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
            return Turn(f"Sorry, {exc}", self._state, highlight, None, self.holding, others)
        return self._guarded(lambda: self._HANDLERS[self._state](self, parse(text)))

    # --- the state table -------------------------------------------------------------------

    def _await_command(self, u: Utterance) -> tuple[_Reply, State]:
        held = self.holding is not None
        if u.intent is Intent.BYE:
            return _Reply("Goodbye."), State.DONE
        if u.intent in (Intent.PICK, Intent.PICK_PLACE) or (
            u.intent is Intent.CORRECTION and not held
        ):
            if held:
                return _Reply(f"I am already holding {self._held()}. {self._prompt()}"), (
                    State.AWAIT_COMMAND
                )
            if not u.target:
                return _Reply("What should I pick up?"), State.AWAIT_COMMAND
            return self._ground(_Task("pick", u.target, [], then_place=u.place))
        if u.intent is Intent.PLACE or (u.intent is Intent.CORRECTION and held):
            where = u.place if u.intent is Intent.PLACE else u.target
            if not held:
                return _Reply("I am not holding anything. What should I pick up?"), (
                    State.AWAIT_COMMAND
                )
            if not where:
                return _Reply(f"Where should I put {self._held()}?"), State.AWAIT_COMMAND
            return self._ground(_Task("place", where, []))
        if u.intent in (Intent.YES, Intent.NO):
            return _Reply(f"I have not asked anything. {self._prompt()}"), State.AWAIT_COMMAND
        if u.intent is Intent.CANCEL:
            return _Reply(f"Okay, nothing to cancel. {self._prompt()}"), State.AWAIT_COMMAND
        if u.intent is Intent.EMPTY or not u.target:
            return _Reply(f"I did not hear anything. {self._prompt()}"), State.AWAIT_COMMAND
        return _Reply(f"Sorry, I did not understand '{u.target}'. {self._prompt(True)}"), (
            State.AWAIT_COMMAND
        )

    def _await_confirm(self, u: Utterance) -> tuple[_Reply, State]:
        task = self._task
        if task is None or task.current is None:  # cannot happen; recover anyway
            self._task = None
            return self._await_command(u)
        if u.intent is Intent.YES:
            return self._execute(task, task.current)
        if u.intent is Intent.NO:
            task.rejected.append(task.current.box)
            return self._next(task, self.grounder.query(task.text, exclude=task.rejected))
        if u.intent is Intent.CORRECTION and u.target:
            return self._correct(task, u.target)
        if u.intent is Intent.CANCEL:
            self._task = None
            self.robot.home()
            return _Reply(f"Okay, I stopped. {self._prompt()}"), State.AWAIT_COMMAND
        if u.intent in (Intent.PICK, Intent.PLACE, Intent.PICK_PLACE, Intent.BYE):
            self._task = None
            return self._await_command(u)
        question = self._question_text(task.current, task.text)
        return _Reply(
            f"Please answer yes or no, or tell me which one you mean. {question}",
            Highlight.of(task.current),
        ), State.AWAIT_CONFIRM

    _HANDLERS: dict[State, Callable[[DialogManager, Utterance], tuple[_Reply, State]]] = {
        State.AWAIT_COMMAND: _await_command,
        State.AWAIT_CONFIRM: _await_confirm,
        State.DONE: _await_command,
    }

    # --- grounding and questions -----------------------------------------------------------

    def _ground(self, task: _Task) -> tuple[_Reply, State]:
        """Ground a new command's words and ask about the best candidate."""
        self._ensure_loaded()
        result = self.grounder.query(task.text)
        if result.target is None:
            return _Reply(
                f"{not_seen(task.text, result)} {self._prompt()}", grounding=result
            ), State.AWAIT_COMMAND
        task.relevant = [c.box for c in result.candidates if c.relevant]
        return self._next(task, result)

    def _next(self, task: _Task, result: GroundingResult) -> tuple[_Reply, State]:
        """Ask about the best remaining relevant candidate of `result`, or say none is left."""
        task.result = result
        left = [
            c for c in result.candidates
            if _in(c.box, task.relevant) and not _in(c.box, task.rejected)
        ]  # fmt: skip
        if not left:
            self._task = None
            self.robot.home()
            tried = "the one I showed" if len(task.rejected) == 1 else "those"
            return _Reply(
                f"I have no other candidate for '{task.text}' than {tried}. "
                "Could you say it another way?",
                grounding=result,
            ), State.AWAIT_COMMAND
        best = left[0]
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
            question = "I am not sure, but " + question[0].lower() + question[1:]
        others = tuple(Highlight.of(c) for c in left[1:])
        return _Reply(question, Highlight.of(best), None, others, result), State.AWAIT_CONFIRM

    def _correct(self, task: _Task, text: str) -> tuple[_Reply, State]:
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

    def _execute(self, task: _Task, target: Candidate) -> tuple[_Reply, State]:
        """The person said yes: pick it, or put the held object on / in it."""
        self._task = None
        shown = Highlight.of(target)
        name = in_their_words(target.caption, task.text)
        if target.centroid is None:
            return _Reply(
                f"I cannot tell where the {name} is (no depth there). {self._prompt()}",
                shown,
            ), State.AWAIT_COMMAND
        extent = self._extent(target)
        if task.action == "pick":
            if self.cfg.point:
                self.robot.home()  # pick from home, as the skills are benchmarked
            result = self.robot.pick_at(target.centroid, extent)
            self._reload()
            action = Action("pick", result.ok, result.object_id if result.ok else None)
            if not result.ok:
                say = f"I could not grasp it: {_reason(result)}. {self._prompt()}"
                return _Reply(say, shown, action), State.AWAIT_COMMAND
            self._held_caption = name
            if task.then_place:
                reply, state = self._ground(_Task("place", task.then_place, []))
                say = f"I have the {name}. {reply.say}"
                return _Reply(say, reply.highlight, action, reply.others, reply.grounding), state
            say = f"I picked up the {name}. Where should I put it?"
            return _Reply(say, shown, action), State.AWAIT_COMMAND
        relation = self.robot.relation_at(target.centroid, extent)
        if relation not in (IN, ON):
            why = relation or "I cannot find it any more"
            return _Reply(
                f"I cannot put {self._held()} there: {why}. {self._prompt()}", shown
            ), State.AWAIT_COMMAND
        held = self._held()
        result = self.robot.place_at(target.centroid, extent)
        self._reload()
        action = Action("place", result.ok, result.object_id)
        if result.ok:
            self._held_caption = None
            return _Reply(
                f"Done: {held} is {relation} the {name}. {self._prompt()}", shown, action
            ), State.AWAIT_COMMAND
        if self.holding is None:
            self._held_caption = None
        say = f"I could not put it {relation} the {name}: {_reason(result)}. "
        return _Reply(say + self._prompt(), shown, action), State.AWAIT_COMMAND

    # --- helpers ---------------------------------------------------------------------------

    def _guarded(self, step: Callable[[], tuple[_Reply, State]]) -> Turn:
        """Run a step; any failure becomes an apology and the dialogue goes on."""
        try:
            reply, state = step()
        except GroundingError as exc:  # words the grounder cannot take (over 200 of them)
            self._task = None
            reply, state = _Reply(f"Sorry, {exc} {self._prompt()}"), State.AWAIT_COMMAND
        except Exception as exc:  # noqa: BLE001 - the manager never raises for user input
            log.exception("dialogue step failed")
            self.failures += 1
            self._task = None
            reply = _Reply(f"Sorry, something went wrong ({exc}). {self._prompt()}")
            state = State.AWAIT_COMMAND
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
        if self.holding is not None:
            return f"Where should I put {self._held()}?"
        return f"What should I pick up{', ' + EXAMPLES if examples else ''}?"

    def _held(self) -> str:
        return f"the {self._held_caption}" if self._held_caption else "what I am holding"

    @staticmethod
    def _extent(candidate: Candidate) -> float:
        """Metres beyond an object's footprint that still count as the candidate: half the
        narrow side of its points' box (Candidate.extent), 0 when unknown."""
        extent = candidate.extent
        return 0.0 if extent is None else 0.5 * float(min(extent[0], extent[1]))
