"""Pointing at an object: the gripper hovers above it, fingers closed, pointing down at it (the
paper's robot shows its guess this way before asking); `sim.skills.Robot.point_at`.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from sim.grasps import downwards, frame, horizontal
from sim.transit import NoWay

if TYPE_CHECKING:
    from sim.skills import Robot

# The hand hovers POINT_HEIGHT m above the object's top along its axis, fingers closed to
# POINT_FINGERS rad, higher by POINT_HOLDING when it holds something; far objects get a lean.
POINT_HEIGHT = 0.15
POINT_HOLDING = 0.25
POINT_FINGERS = 1.2
POINT_TILTS = (0.0, 0.35, 0.6)


def point_at(robot: Robot, object_id: int) -> bool:
    """Moves the robot's arm to hover over the object (an id in the world), pointing down at it,
    holding or not; False, nothing moved, where no tilt of POINT_TILTS has a pose and a way."""
    world, arm = robot.world, robot.arm
    pos, _ = world.object_pose(object_id)
    _, hi = world.aabb(object_id)
    azimuth = math.atan2(pos[1], pos[0])
    q_now = arm.q()
    holding = robot.holding is not None
    attached = robot._held_offset if holding else None
    exclude = (robot.holding,) if robot.holding is not None else ()
    fingers = None if holding else (POINT_FINGERS, 0.0)
    height = POINT_HEIGHT + (POINT_HOLDING if holding else 0.0)
    for tilt in POINT_TILTS:
        approach = downwards(azimuth, tilt)
        orn = frame(horizontal(azimuth + math.pi / 2), approach)
        hover = np.array([pos[0], pos[1], hi[2]]) - height * approach
        q = robot.kin.ik(hover, orn, seed=q_now, random_seeds=6)
        if q is None:
            continue
        path = robot.transit.to(q_now, hover, orn, q, world.obstacles(*exclude), attached, fingers)
        if isinstance(path, NoWay):
            continue
        if fingers is not None:
            arm.move_fingers(*fingers)
        arm.move(path)
        return True
    return False
