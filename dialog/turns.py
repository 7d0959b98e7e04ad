"""What a turn of the dialogue is made of: the states, what the robot shows and does, and the
reply a handler of the transition table (dialog.manager.TABLE) returns with the next state."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from grounding import Candidate, GroundingResult, box_iou, place_json

Box = tuple[float, float, float, float]


class State(Enum):
    """Where the dialogue is: awaiting a command, confirming the object to pick or the place to
    put the held one, or done (the person said goodbye; a new command starts again)."""

    AWAIT_COMMAND = "await_command"
    CONFIRM_PICK = "confirm_pick"
    CONFIRM_PLACE = "confirm_place"
    CONFIRM_SET = "confirm_set"  # "Do you mean these three red blocks?"
    AWAIT_SET_PLACE = "await_set_place"  # the set confirmed, where to put it not yet said
    DONE = "done"

    @property
    def confirming(self) -> bool:
        """Whether a yes/no question about a candidate (or a set of them) is open."""
        return self in (State.CONFIRM_PICK, State.CONFIRM_PLACE, State.CONFIRM_SET)

    @property
    def keeps_task(self) -> bool:
        """Whether the command being resolved lives on into the next turn."""
        return self.confirming or self is State.AWAIT_SET_PLACE

    @property
    def contract(self) -> str:
        """The state as CONTRACT.md's JSON names it: every confirmation is "await_confirm",
        awaiting where to put a set "await_command"."""
        if self.confirming:
            return "await_confirm"
        return "await_command" if self is State.AWAIT_SET_PLACE else self.value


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
    simulator id, None when empty). grounding: the last query's result (for plots).
    highlights: the set it shows at once ("Do you mean these three red blocks?"), empty when it
    shows none; actions: every action of the turn in order when it took several (`action` is
    the last); names: every taught name and the robot's id of its object ("my mug": 3)."""

    say: str
    state: State
    highlight: Highlight | None
    action: Action | None
    holding: int | None
    others: tuple[Highlight, ...] = ()
    grounding: GroundingResult | None = None
    highlights: tuple[Highlight, ...] = ()
    actions: tuple[Action, ...] = ()
    names: Mapping[str, int] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The `refground dialog --jsonl` line of CONTRACT.md: `highlights` only when a set is
        shown, `actions` only when the turn took several, `names` once one is taught."""
        line: dict[str, Any] = {
            "say": self.say,
            "state": self.state.contract,
            "highlight": None if self.highlight is None else self.highlight.to_json(),
            "action": None if self.action is None else self.action.to_json(),
            "holding": self.holding,
        }
        if self.highlights:
            line["highlights"] = [h.to_json() for h in self.highlights]
        if len(self.actions) > 1:
            line["actions"] = [a.to_json() for a in self.actions]
        if self.names:
            line["names"] = dict(self.names)
        return line


@dataclass(frozen=True)
class Reply:
    """What a handler says and shows; it returns it with the next state."""

    say: str
    highlight: Highlight | None = None
    action: Action | None = None
    others: tuple[Highlight, ...] = ()
    grounding: GroundingResult | None = None
    highlights: tuple[Highlight, ...] = ()
    actions: tuple[Action, ...] = ()


def _same(a: Sequence[float], b: Sequence[float], iou: float = 0.5) -> bool:
    """Whether two XYXY boxes are the same object (IoU above RefCOCO's 0.5)."""
    return float(box_iou(np.array([a], float), np.array([b], float))[0, 0]) > iou


def _in(box: Sequence[float], boxes: Sequence[Sequence[float]]) -> bool:
    return any(_same(box, b) for b in boxes)


@dataclass
class Task:
    """One command being resolved: the action, the words grounded, the candidates they made
    relevant, the ones the person rejected, the one asked about (and the query that ranked it),
    and for a combined command where to put the object afterwards. Whether the place is "in"
    or "on" is the target's to say (DialogRobot.relation_at), not the preposition said. A set's
    task carries its members, picked and placed one after another once the place is confirmed."""

    action: str  # "pick" | "place"
    text: str
    relevant: list[Box]
    rejected: list[Box] = field(default_factory=list)
    current: Candidate | None = None
    result: GroundingResult | None = None
    then_place: str | None = None
    members: list[Candidate] | None = None  # a set ("all the red blocks"), best first
    of: str | None = None  # a set's place: the set's own description ("the red block")
    count: int | None = None  # how many the person said there are ("both", "the three")
    # A set narrowed by a correction: the members before, and where it was a drop ("not the
    # pink one") the others those words may mean, best first (a "no" then drops the next of them
    # instead, `dialog.sets.no`).
    undo: tuple[list[Candidate], list[Candidate]] | None = None
    few: bool = False  # a plural that fits one object ("all the mugs": "I see only one mug")
    grown: list[Candidate] | None = None  # the set before a "no" added a candidate to it


Step = tuple[Reply, State]


def same(a: Sequence[float], b: Sequence[float], iou: float = 0.5) -> bool:
    """Whether two XYXY boxes are the same object (IoU above RefCOCO's 0.5)."""
    return float(box_iou(np.array([a], float), np.array([b], float))[0, 0]) > iou


def within(box: Sequence[float], boxes: Sequence[Sequence[float]]) -> bool:
    """Whether `box` is one of `boxes` (`same`)."""
    return any(same(box, b) for b in boxes)
