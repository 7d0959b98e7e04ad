"""Over a target that holds something taller than its own top, the hand hovers above that and is
planned only where the arm reaches straight down to the target's top from there (sim.place)."""

from __future__ import annotations

import numpy as np
import pytest

from sim import SceneConfig, World
from sim.place import Hover, hover_poses
from sim.skills import Robot
from sim.support import check_support, contents, poses


@pytest.mark.slow
def test_the_third_bottle_is_let_go_down_on_the_plate_beside_a_tall_one() -> None:
    # Seed 73 (bench --beyond sets): bottles 5 (26 cm tall), 2 and 7 onto the blue plate 1, in
    # that order. Over the plate holding bottle 5 the hand hovers 28 cm up; at the first spot
    # for bottle 7, near the robot's base, the arm could reach only a third of the way down
    # from there and let the bottle go 18 cm above the plate, in every rehearsal of the dialogue.
    with World(SceneConfig(seed=73, objects=8)) as world:
        robot = Robot(world)
        assert world.spec(1).category == "plate"
        assert {world.spec(i).category for i in (5, 2, 7)} == {"bottle"}
        before = poses(world)
        for k, held in enumerate((5, 2)):
            assert robot.pick(held).ok
            assert robot.place(1, after=[2, 7][k:]).ok
        assert set(contents(world, 1)) == {5, 2}
        assert robot.pick(7).ok
        plate_top = float(world.aabb(1)[1][2])
        reach = float(world.aabb(5)[1][2]) - plate_top  # the hover is above bottle 5
        assert reach > 0.2
        args = (world, robot.quiet_arm, robot.kin, robot.transit, world.spec(7), world.spec(1))
        hovers = [h for h in hover_poses(*args, robot._held_offset, 4) if isinstance(h, Hover)]
        assert hovers
        for h in hovers[:3]:
            down = h.position - np.array([0.0, 0.0, reach])
            assert robot.arm.line(h.q, h.position, down, h.orientation) is not None
        placed = robot.place(1)
        assert placed.ok, placed.reason
        robot.close()
        for held in (5, 2, 7):
            verdict = check_support(world, held, 1, before)
            assert verdict.ok, verdict.reason
