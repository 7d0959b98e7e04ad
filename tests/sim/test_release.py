"""Letting go: a finger of an off-centre grip opens from where it closed (`sim.place`), and a
place the robot keeps lasts (`sim.support.keeps`)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from sim import SceneConfig, World
from sim.skills import Robot
from sim.support import check_support, poses


@pytest.mark.slow
def test_a_small_ball_held_off_centre_goes_into_a_bowl_without_pushing_it() -> None:
    """Scene 0: the 4.6 cm gray ball is held off-centre, one finger far more closed than the
    other; opened from the other's angle, that finger swept into the bowl's wall and pushed the
    bowl 2 cm in every rehearsal. Opened from its own angle it lets go and the bowl stays."""
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        bowl = np.array(world.object_position(5))
        assert robot.pick(4).ok
        fingers = robot.arm.fingers()
        assert abs(float(fingers[0] - fingers[1])) > 0.2  # off-centre: one finger closed further
        placed = robot.place(5)
        assert placed.ok, placed.reason
        assert np.linalg.norm(np.array(world.object_position(5)) - bowl) < 0.01
        robot.close()


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "pick_id", "target_id"), [(119, 4, 5), (129, 6, 8)])
def test_a_place_the_robot_keeps_still_passes_the_support_check_10_s_later(
    seed: int, pick_id: int, target_id: int
) -> None:
    """`sim.support.keeps`: scene 129's mug set with its centre at the can's edge, and scene
    119's can left with the fingers of an arm that found no way home pressing on it, passed the
    plain support check and failed it 10 s later. What the robot keeps now lasts, or it is not
    kept."""
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(pick_id).ok
        before = poses(world)
        placed = robot.place(target_id)
        if placed.ok:
            for _ in range(10 * 240):
                p.stepSimulation(physicsClientId=world.client)
            assert check_support(world, pick_id, target_id, before).ok
        else:
            assert placed.reason and robot.holding == pick_id
        robot.close()
