"""Moves that take and let go of nothing: pointing at an object (the gripper hovers above it,
fingers closed, pointing down at it: the paper's robot shows its guess this way before asking;
`sim.skills.Robot.point_at`) and going home (`sim.skills.Robot.home`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pybullet as p

from sim.grasps import downwards, frame, horizontal
from sim.grip import upright_roll
from sim.mico import HOME
from sim.rehearsal import Rehearsal
from sim.result import SLIPPED, SkillResult
from sim.transit import NoWay

if TYPE_CHECKING:
    from sim.skills import Robot

HAND_CAUGHT = "the open hand could not get clear of it"  # a release with no way home after it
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


def go_home(robot: Robot) -> bool:
    """Moves the robot's arm to HOME (up and back, out of the camera's view), rising first if
    needed (`sim.transit.Transit.home`), a held object stood up as far as the wrist turns; False,
    nothing moved, where no way is free."""
    attached = robot._held_offset if robot.holding is not None else None
    exclude = (robot.holding,) if robot.holding is not None else ()
    legs = robot.transit.home(robot.arm.q(), robot.world.obstacles(*exclude), attached)
    if legs is None:
        return False
    if attached is not None:
        legs = [*legs[:-1], np.vstack([legs[-1][:-1], upright_roll(robot.kin, HOME, attached)])]
    for leg in legs:
        robot.arm.move(leg)
    return True


def home_after_release(robot: Robot, let_go: int, q_hover: np.ndarray) -> bool:
    """Home after letting go of object `let_go` (scene id) below the hover pose (joint angles
    `q_hover`): as any way home (`go_home`); else with the fingers opened all the way first (from
    above, the open fingers of a wide cup's grip still touched its rim, and every way up dragged
    it: spent seed 241); else back to the hover pose first, straight in joint space, where
    nothing but that object and the table is in the way (from the front, low over the table, the
    hand found no line straight up and no way round the bowl beside it: spent seed 245). Each is
    tried on a saved state and kept only where it got home; whether it moved the object, the
    check after the release judges. False where none did: the hand is where it let go."""
    if go_home(robot):
        return True
    arm, world = robot.arm, robot.world
    tips = p.getJointStates(arm.body, list(arm.joints.tips), physicsClientId=world.client)
    skip = {world.table_body, world.bodies[let_go]}
    others = [b for b in world.obstacles() if b not in skip]

    def opened() -> bool:
        arm.move_fingers(0.0, min(state[0] for state in tips))
        return True

    def back_up() -> bool:
        up = np.array([arm.q(), q_hover])
        if arm.first_collision(up, others, None, 0.0) is not None:
            return False
        arm.move(up)
        return True

    for way in (opened, back_up):
        with Rehearsal(world, arm) as trial:
            if way() and go_home(robot):
                trial.keep()
        if trial.kept:
            return True
    return False


def in_hand(robot: Robot, move: Callable[[], SkillResult]) -> SkillResult:
    """A move that takes and lets go of nothing; with an object in the hand, rehearsed first:
    where the object would fall out of the fingers on the way, the arm stays where it is and says
    so (going home from a place that was not planned, a wide cup held from above fell out and lay
    on the table while the robot held it still: dev --beyond seed 46)."""
    held = robot.holding
    if held is None:
        return move()

    def carried() -> SkillResult:
        result = move()
        if result.ok and not robot._touches_both_fingers(held):
            # Put back after a rehearsal; after the run for real (the watched arm's may end
            # apart from its rehearsal), what the robot holds is what it does.
            robot.holding, robot._held_offset, robot._held_family = None, None, None
            why = f"{robot.world.name_of(robot.world.bodies[held])} would fall out of the hand"
            return SkillResult(False, None, why, held, SLIPPED)
        return result

    return robot._try(carried)
