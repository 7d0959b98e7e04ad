"""The robot and the grounder as the dialogue manager sees them, with hooks for the screen:
nothing here decides anything, it only tells the app what is about to happen.

    robot = ObservedRobot(SimDialogRobot(world, sim_robot), on_action=app.on_action)
    grounder = RecordingGrounder(build_models())     # a Grounder that keeps its last answers
    manager = DialogManager(grounder, robot)
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from app.bridge.frames import to_frame
from app.bridge.robot_adapter import SimDialogRobot
from dialog.protocols import ActionResult
from grounding import Candidate, Frame, Grounder, GroundingResult
from sim import RenderedFrame, render

# on_action(kind, position, extent): kind is "point", "pick", "place", "put_down" (on the table,
# "put it back") or "home"; position the world point (x, y, z) metres it acts at (None for
# home), extent metres around it.
ActionHook = Callable[[str, tuple[float, ...] | None, float], None]


class ObservedRobot:
    """The simulated robot of `app.bridge.robot_adapter` (dialog.protocols.DialogRobot), calling
    `on_action` before each motion. `inner` may be replaced (New scene); `last_frame` is the
    latest frame `capture` gave the grounder, `last_rendered` the same frame as rendered."""

    def __init__(self, inner: SimDialogRobot, on_action: ActionHook | None = None) -> None:
        self.inner = inner
        self.on_action = on_action
        self.last_frame: Frame | None = None
        self.last_rendered: RenderedFrame | None = None

    @property
    def holding(self) -> int | None:
        """The simulator id of the object in the gripper, or None."""
        return self.inner.holding

    def _tell(self, kind: str, position: Sequence[float] | None, extent: float) -> None:
        if self.on_action is not None:
            where = None if position is None else tuple(float(v) for v in position)
            self.on_action(kind, where, float(extent))

    def point_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        self._tell("point", position, extent)
        return self.inner.point_at(position, extent)

    def pick_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        self._tell("pick", position, extent)
        return self.inner.pick_at(position, extent)

    def place_at(
        self,
        position: Sequence[float],
        extent: float = 0.0,
        then: Sequence[tuple[Sequence[float], float]] = (),
    ) -> ActionResult:
        self._tell("place", position, extent)
        return self.inner.place_at(position, extent, then)

    def put_down_at(self, position: Sequence[float]) -> ActionResult:
        self._tell("put_down", position, 0.0)
        return self.inner.put_down_at(position)

    def identify(self, position: Sequence[float], extent: float = 0.0) -> int | None:
        return self.inner.identify(position, extent)

    def relation_at(self, position: Sequence[float], extent: float = 0.0) -> str | None:
        return self.inner.relation_at(position, extent)

    def capture(self) -> Frame:
        """What `inner.capture` gives, keeping the rendered frame too (the app shows its cloud)."""
        self.last_rendered = render(self.inner.world, self.inner.camera)
        self.last_frame = to_frame(self.last_rendered)
        return self.last_frame

    def home(self) -> ActionResult:
        self._tell("home", None, 0.0)
        return self.inner.home()


class RecordingGrounder(Grounder):
    """A Grounder that keeps its latest answer (for the screen), None after a new `load`;
    `last_members` the latest set `members` found (best first; its query is `last`), () after a
    new `load`."""

    last: GroundingResult | None = None
    last_members: tuple[Candidate, ...] = ()

    def load(
        self, frame: Frame, boxes: np.ndarray | Sequence[Sequence[float]] | None = None
    ) -> None:
        super().load(frame, boxes)
        self.last = None
        self.last_members = ()

    def query(
        self,
        text: str,
        exclude: Sequence[Sequence[float]] = (),
        combine: str | None = None,
    ) -> GroundingResult:
        result = super().query(text, exclude, combine)
        self.last = result
        return result

    def members(self, text: str) -> list[Candidate]:
        found = super().members(text)  # queries through `query`: `last` is its result
        self.last_members = tuple(found)
        return found
