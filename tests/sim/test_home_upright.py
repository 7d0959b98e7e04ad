"""Going home with an object in the hand, the wrist turns it as near upright as it can
(sim.grip.upright_roll, sim.skills.Robot.home), by a way rehearsed to keep it in the hand
(sim.point.in_hand)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from sim import Robot, World
from sim.scene import SceneConfig

SEED, CUP = 35, 1  # a cup taken from the front
UPRIGHT_AT_HOME = math.radians(30)  # HOME's hand leans 25 degrees; the wrist turned as it was: 51


def test_an_object_carried_home_stands_as_near_upright_as_the_wrist_allows() -> None:
    with World(SceneConfig(seed=SEED, objects=8), robot=True) as world:
        robot = Robot(world)
        assert robot.pick(CUP).ok
        assert robot.home().ok
        assert robot.holding == CUP
        _, orn = world.object_pose(CUP)
        up = p.getMatrixFromQuaternion(orn.tolist())[8]
        assert math.acos(min(1.0, up)) < UPRIGHT_AT_HOME


@pytest.mark.slow
def test_going_home_with_an_object_that_would_fall_out_on_the_way_stays_put() -> None:
    """Dev `--beyond` seed 46: the wide black cup held from above, after its place into the
    shallow bowl failed, falls out of the fingers on the way home; the move is rehearsed with
    it in the hand first, and refused with why: nothing moves, the cup still held."""
    with World(SceneConfig(seed=46, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(2).ok
        assert not robot.place(1).ok
        q, before = robot.arm.q().copy(), np.array(world.object_position(2))
        home = robot.home()
        assert not home.ok and home.reason == "the black cup would fall out of the hand"
        assert robot.holding == 2 and robot._touches_both_fingers(2)
        assert np.abs(robot.arm.q() - q).max() < 1e-6
        assert np.abs(np.array(world.object_position(2)) - before).max() < 1e-6
        assert robot.put_down(before[:2]).ok  # from there, it can still be put down
        robot.close()
