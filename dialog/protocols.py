"""The seams of the dialogue: the grounder and the robot it talks to (the app wires real ones).

`grounding.Grounder` fits `DialogGrounder` as it is (load, query, members, ask: the dialogue
knows no networks); the app adapts `sim.Robot` (a world, its arm and camera) to `DialogRobot`
(app/bridge/robot_adapter.py). Positions are world metres (z up, origin at the robot base); extents
metres.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from grounding import Candidate, Frame, GroundingResult, Question

IN, ON = "in", "on"


@dataclass(frozen=True)
class ActionResult:
    """What a robot skill did: ok; reason, a clause a person can read ("it is too flat for the
    gripper"), when not; object_id, the simulator id of the object the gripper took (pick) or
    let go of (place), None when it acted on none; position, where that object was picked
    from (pick) or now is (place, put down), world metres, as the robot knows it (a real robot
    from its arm's pose), None when unknown. The dialogue follows taught names and "put it back"
    by it."""

    ok: bool
    reason: str | None = None
    object_id: int | None = None
    position: tuple[float, float, float] | None = None


class DialogRobot(Protocol):
    """A robot the dialogue can point with, pick and place with, and look through."""

    @property
    def holding(self) -> int | None:
        """The simulator id of the object in the gripper, None when empty."""
        ...

    def point_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        """Point at the object nearest `position` (within `extent` metres of its footprint)."""
        ...

    def pick_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        """Pick the object nearest `position`."""
        ...

    def place_at(
        self,
        position: Sequence[float],
        extent: float = 0.0,
        then: Sequence[tuple[Sequence[float], float]] = (),
    ) -> ActionResult:
        """Put the held object on or in the object nearest `position`; `then`: (position,
        extent) of the objects to be put there next (a set one by one), for which it leaves
        room."""
        ...

    def put_down_at(self, position: Sequence[float]) -> ActionResult:
        """Put the held object down on the table at `position` (x, y; z is ignored), or as near
        it as the table is free; ok only when it stands on the table there ("put it back")."""
        ...

    def identify(self, position: Sequence[float], extent: float = 0.0) -> int | None:
        """The robot's id of the object nearest `position` (the simulator's id; a real robot's
        tracker's), None when none is there: the id a taught name is reported with."""
        ...

    def relation_at(self, position: Sequence[float], extent: float = 0.0) -> str | None:
        """How the object nearest `position` takes the held object: IN or ON; any other text
        says why it cannot ("a ball cannot hold anything"); None when no object is there."""
        ...

    def capture(self) -> Frame:
        """A new camera frame of the scene as it is now."""
        ...

    def home(self) -> ActionResult:
        """Move the arm out of the camera's view."""
        ...


class DialogGrounder(Protocol):
    """A grounder in the manner of grounding.Grounder: `load` a frame once, `query` often, and
    `ask` the models' question about one of the candidates."""

    def load(self, frame: Frame) -> None:
        """Embed a new scene."""
        ...

    def query(self, text: str, exclude: Sequence[Sequence[float]] = ()) -> GroundingResult:
        """Rank every proposal of the loaded scene for `text`; `exclude`: rejected XYXY boxes."""
        ...

    def members(self, text: str) -> list[Candidate]:
        """Every candidate of the loaded scene that `text` fits on its own, best first (a set:
        "the red block" of "all the red blocks")."""
        ...

    def ask(self, index: int) -> Question:
        """The question about proposal `index` (`Candidate.index`) of the loaded scene."""
        ...
