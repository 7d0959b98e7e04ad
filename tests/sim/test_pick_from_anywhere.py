"""Picks: from wherever the arm is as from HOME (`sim.pick.plan_pick`), and a grasp that held on
the lift kept without the carry when the carry shook the object loose (`sim.skills.Robot`)."""

from __future__ import annotations

import pytest

from sim import SceneConfig, World
from sim.skills import Robot


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "object_id"), [(19, 5), (29, 1)])
def test_a_pick_after_pointing_at_the_object_finds_the_grasps_home_finds(
    seed: int, object_id: int
) -> None:
    """The dialogue points at an object before it picks it. From the pointing pose the IK
    branch nearest the arm folded the forearm into a neighbour (scene 19: the white bowl beside
    the bowl; scene 29: the pink bottle beside the block) on every grasp; the branch nearest
    HOME is free, as it is when the pick starts from HOME."""
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        assert robot.point_at(object_id).ok
        picked = robot.pick(object_id)
        assert picked.ok, picked.reason
        assert robot.holding == object_id
        robot.close()


@pytest.mark.slow
def test_a_grasp_that_drops_the_object_on_the_way_to_the_carry_pose_is_tried_without_it() -> None:
    """Scene 22: the 15 x 10 x 8 cm box is lifted by a grasp across its 10 cm side but falls on
    the fast swing to the carry pose; the same grasp rehearsed again with the arm staying where
    it lifted holds it."""
    with World(SceneConfig(seed=22, objects=8)) as world:
        robot = Robot(world)
        picked = robot.pick(7)
        assert picked.ok and picked.rehearsals >= 2, picked.reason
        assert robot.holding == 7
        assert world.object_position(7)[2] > 0.05
        robot.close()
