"""Letting go: a finger of an off-centre grip opens from where it closed (`sim.release`), fingers
free of the object open on before the hand backs off, and a place the robot keeps lasts
(`sim.support.keeps`)."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from sim import SceneConfig, World
from sim.place import Hover, hover_poses
from sim.release import guarded_release
from sim.skills import Robot
from sim.support import check_support, keeps, poses


@pytest.mark.slow
def test_a_small_ball_goes_into_a_bowl_without_pushing_it() -> None:
    """Scene 0: the 4.6 cm gray ball was held off-centre, one finger far more closed than the
    other; opened from the other's angle, that finger swept into the bowl's wall and pushed the
    bowl 2 cm in every rehearsal, and opened from its own angle it let go and the bowl stayed.
    Since a ball held above its middle is a flawed grip (`sim.grip.hold_flaw`), another grasp
    holds it nearly centred (the fingers 0.03 rad apart, not more than 0.2): the bowl must
    still stay."""
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        bowl = np.array(world.object_position(5))
        assert robot.pick(4).ok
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


@pytest.mark.slow
def test_fingers_free_of_a_bottle_open_on_before_the_hand_backs_off() -> None:
    """Scene 5: the 5.4 cm gray bottle (3), held from the front, goes down into the black bowl
    (5). Barely free of it, the fingers' tips still reached round it, and backing off pulled it
    along: still caught in the gripper. Opened on until fully open (or touching something else),
    they leave it standing in the bowl from the first hover pose."""
    with World(SceneConfig(seed=5, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(3).ok
        assert world.spec(3).category == "bottle" and world.spec(5).category == "bowl"
        before = poses(world)
        assert robot._held_offset is not None
        args = (world, robot.arm, robot.kin, robot.transit, world.spec(3), world.spec(5))
        hover = next(h for h in hover_poses(*args, robot._held_offset, 4) if isinstance(h, Hover))
        assert (
            guarded_release(world, robot.arm, robot.transit, world.spec(3), 5, hover, 0.08) is None
        )
        touching = p.getContactPoints(robot.arm.body, world.bodies[3], physicsClientId=world.client)
        assert not touching
        assert float(robot.arm.fingers().max()) < 0.1  # opened on, fully: nothing else was near
        robot.holding, robot._held_offset = None, None
        assert robot.home().ok
        world.settle()
        verdict = keeps(world, 3, 5, before)
        assert verdict.ok, verdict.reason
        robot.close()
