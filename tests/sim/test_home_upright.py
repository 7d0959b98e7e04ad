"""Going home with an object in the hand, the wrist turns it as near upright as it can
(sim.grip.upright_roll, sim.skills.Robot.home)."""

from __future__ import annotations

import math

import pybullet as p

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
