"""The simulated MICO as the dialogue's robot (dialog.protocols.DialogRobot).

    with World(SceneConfig(seed=3)) as world:
        robot = SimDialogRobot(world)
        manager = DialogManager(Grounder(), robot)

World points come from the grounder's centroids; the object a point means is the one whose
footprint is nearest it (as `sim.Robot.object_near` measures), so `object_id` is always the id
the gripper really took or let go of. Where the point lies on several footprints (a block in a
bowl), the one whose size is nearest the grounded extent is meant, then the one whose centre is
nearest the point; a place or a pointing first prefers an object that stands on the table over
one lying in or on another (the bowl, not the block already in it: `_target`).
`ActionResult.position` is where the simulator has the object: before a pick, after a place or
a put down; a real robot would take it from its arm's pose at the grasp and at the release.
Reasons are for people: the object acted on is "it", others are named by colour
and category ("the blue bowl"), never by id, as `sim.SkillResult.reason` already words them.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from app.bridge.frames import to_frame
from dialog.protocols import ActionResult
from grounding import Frame
from sim import CameraConfig, Robot, SkillResult, World, place_relation, render
from sim.skills import BLOCKED, UNREACHABLE
from sim.support import on_table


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

    def _result(
        self, skill: SkillResult, object_id: int | None, where: Sequence[float] | None = None
    ) -> ActionResult:
        """The skill's outcome for the dialogue: its reason is already a clause for people (the
        object acted on is "it", others are named by colour and category); `where` the object's
        position (world metres) to report, when it acted on one."""
        position = None
        if where is not None and object_id is not None:
            position = (float(where[0]), float(where[1]), float(where[2]))
        return ActionResult(skill.ok, skill.reason, object_id, position)

    def _nearest(
        self,
        position: Sequence[float],
        extent: float,
        exclude: int | None = None,
        standing_first: bool = False,
    ) -> int | None:
        """The object `position` means, within pick_at_distance + extent of its footprint (None
        when none is): the nearest footprint; among several that hold the point, one standing on
        the table first (when standing_first), then the one whose size (half its narrow side) is
        nearest `extent` (when given), then the one whose centre is nearest the point."""
        point = np.asarray(position, float)
        limit = self.robot.config.pick_at_distance + extent
        ranked = []
        for i in self.world.bodies:
            if i == exclude:
                continue
            lo, hi = self.world.aabb(i)
            centre = 0.5 * (lo + hi)
            radius = 0.5 * float(np.min(hi[:2] - lo[:2]))
            gap = max(0.0, float(np.linalg.norm(centre[:2] - point[:2])) - radius)
            if gap > limit:
                continue
            lying = standing_first and not on_table(self.world, i)
            size = abs(radius - extent) if extent > 0 else 0.0
            n = min(3, len(point))
            distance = float(np.linalg.norm(centre[:n] - point[:n]))
            ranked.append((gap, lying, size, distance, i))
        return min(ranked)[-1] if ranked else None

    def _target(self, position: Sequence[float], extent: float) -> int | None:
        """The object a place or a pointing at `position` means (`_nearest`), never the held one,
        whose footprint the carry pose may hold over the target (a bowl is 17 cm wide), and an
        object standing on the table before one lying in or on it (the bowl a set goes in, not
        the block put there first)."""
        return self._nearest(position, extent, self.robot.holding, standing_first=True)

    def identify(self, position: Sequence[float], extent: float = 0.0) -> int | None:
        return self._nearest(position, extent)

    def point_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        target = self._target(position, extent)
        if target is None:
            return ActionResult(False, "there is no object there", None)
        return self._result(self.robot.point_at(target), target)

    def pick_at(self, position: Sequence[float], extent: float = 0.0) -> ActionResult:
        found = self._nearest(position, extent)
        if found is None:
            return ActionResult(False, "there is no object there", None)
        before = self.world.object_position(found)
        skill = self.robot.pick(found)
        return self._result(skill, found if skill.ok else None, before)

    def place_at(
        self,
        position: Sequence[float],
        extent: float = 0.0,
        then: Sequence[tuple[Sequence[float], float]] = (),
    ) -> ActionResult:
        self.last_target = self._target(position, extent)
        if self.last_target is None:
            return ActionResult(False, "there is no object there", None)
        target = self.last_target
        after = [i for i in (self._nearest(at, e) for at, e in then) if i is not None]
        return self._release(lambda: self.robot.place(target, after))

    def put_down_at(self, position: Sequence[float]) -> ActionResult:
        xy = tuple(float(v) for v in position[:2])
        return self._release(lambda: self.robot.put_down(xy))

    def _release(self, skill_of: Callable[[], SkillResult]) -> ActionResult:
        """A place or a put down: run it; one that could not be planned leaves the arm where it
        was (sim.skills), and from home the way is often free when it was not from the carry
        pose, so it is tried once more from there."""
        held = self.robot.holding
        skill = skill_of()
        planning = skill.cause in (BLOCKED, UNREACHABLE)
        if planning and self.robot.holding is not None and self.robot.home().ok:
            skill = skill_of()
        released = held if self.robot.holding is None else None
        where = None if released is None else self.world.object_position(released)
        return self._result(skill, released, where)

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
