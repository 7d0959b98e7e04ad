"""The simulated MICO as the dialogue's robot (dialog.protocols.DialogRobot).

    with World(SceneConfig(seed=3)) as world:
        robot = SimDialogRobot(world)
        manager = DialogManager(Grounder(), robot)

World points come from the grounder's centroids; the object nearest one is the simulator's
(`sim.Robot.object_near`), so `object_id` is always the id the gripper really took or let go
of. Reasons are for people: the object acted on is "it", others are named by colour
and category ("the blue bowl"), never by id, as `sim.SkillResult.reason` already words them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from app.bridge.frames import to_frame
from dialog.protocols import ActionResult
from grounding import Frame
from sim import CameraConfig, Robot, SkillResult, World, place_relation, render
from sim.skills import BLOCKED, UNREACHABLE


class SimDialogRobot:
    """A world, its arm (sim.Robot) and its camera, as dialog.DialogRobot. `last_target`: the
    simulator id of the object the last place aimed at (for benchmarks and logs)."""

    def __init__(
        self, world: World, robot: Robot | None = None, camera: CameraConfig | None = None
    ) -> None:
        self.world = world
        self.robot = robot if robot is not None else Robot(world)
        self.camera = camera or CameraConfig()
        self.last_target: int | None = None

    @property
    def holding(self) -> int | None:
        return self.robot.holding

    def close(self) -> None:
        self.robot.close()

    def _result(self, skill: SkillResult, object_id: int | None) -> ActionResult:
        """The skill's outcome for the dialogue: its reason is already a clause for people (the
        object acted on is "it", others are named by colour and category)."""
        return ActionResult(skill.ok, skill.reason, object_id)

    def _target(self, position: Sequence[float], extent: float) -> int | None:
        """The object a place or a pointing at `position` means: the one nearest it
        (`sim.Robot.object_near`), but never the held one, whose footprint the carry pose may
        hold over the target (a bowl is 17 cm wide)."""
        found = self.robot.object_near(position, extent)
        held = self.robot.holding
        if found is None or found != held:
            return found
        xy = np.asarray(position, float)[:2]
        limit = self.robot.config.pick_at_distance + extent
        gaps = []
        for spec in self.world.specs:
            if spec.id == held:
                continue
            centre = np.asarray(self.world.object_position(spec.id))[:2]
            gap = max(0.0, float(np.linalg.norm(centre - xy)) - 0.5 * min(spec.dims[:2]))
            gaps.append((gap, spec.id))
        best = min(gaps, default=None)
        return best[1] if best is not None and best[0] <= limit else None

    def point_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        target = self._target(position, extent)
        if target is None:
            return ActionResult(False, "there is no object there", None)
        return self._result(self.robot.point_at(target), target)

    def pick_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        skill = self.robot.pick_at(position, extent)
        return self._result(skill, skill.object_id if skill.ok else None)

    def place_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        held = self.robot.holding
        self.last_target = self._target(position, extent)
        if self.last_target is None:
            return ActionResult(False, "there is no object there", None)
        skill = self.robot.place(self.last_target)
        planning = skill.cause in (BLOCKED, UNREACHABLE)
        if planning and self.robot.holding is not None and self.robot.home().ok:
            # A place that could not be planned leaves the arm where it was (sim.skills); from
            # home the way is often free when it was not from the carry pose.
            skill = self.robot.place(self.last_target)
        released = held if self.robot.holding is None else None
        return self._result(skill, released)

    def relation_at(self, position: Sequence[float], extent: float = 0.0) -> str | None:
        target = self._target(position, extent)
        if target is None:
            return None
        spec = self.world.spec(target)
        held = self.robot.holding
        why = self.robot.place_refusal(held, target) if held is not None else None
        if why is None:
            relation = place_relation(spec.category)
            why = relation or f"a {spec.category} cannot hold anything"
        return why

    def capture(self) -> Frame:
        return to_frame(render(self.world, self.camera))

    def home(self) -> ActionResult:
        return self._result(self.robot.home(), None)

    def final(self) -> list[dict]:
        """Every object's id and position (metres), as `refground robot` reports them."""
        return [
            {"id": i, "position": [round(v, 4) + 0.0 for v in self.world.object_position(i)]}
            for i in sorted(self.world.bodies)
        ]
