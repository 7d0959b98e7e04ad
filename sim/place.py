"""Placing the way real arms place: hover the held object just above the target, lower it until
the target takes its weight, let go, back off.

`hover_poses` plans where the hand may hover (planning only: IK and collision checks), best
first; `guarded_release` runs one on the arm: down slowly until the held object presses on
something (the force its contacts carry reaches LOAD_SHARE of its weight) or the hand comes
within HAND_GAP of anything else, then the fingers open (by small steps where the object is tall
or narrow, or goes into a container, never further than where they touch its wall), and the hand
backs off. There is no table of release heights:
the descent stops where the object meets the target, whether that is a plate's top, a bowl's
floor or a cup's opening, and `sim.rehearsal` judges the outcome before the arm moves for real.
Positions are world metres, quaternions x y z w, angles rad.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.grasps import horizontal
from sim.mico import Kinematics
from sim.motion import Arm, Attached
from sim.objects import ObjectSpec, local_corners
from sim.support import IN, ON, STANDING, outline_radius, place_relation
from sim.transit import NoWay, Transit
from sim.world import World

# Turns (rad) about the vertical tried for the held object, after the one that keeps the grip
# facing the same way relative to the robot; and leans (rad) outwards of hand and object, for
# far targets.
PLACE_TURNS = (0.0, 0.3, -0.3, 0.6, -0.6, 1.0, -1.0, 1.5, -1.5, math.pi)
PLACE_LEANS = (0.0, 0.3, 0.55)
TALL = 1.5  # objects that stand, taller than this times their width, go down unleaned and slowly
# Off-centre points on a wide flat top (a plate, a big box) over which the object may hover when
# the centre cannot be reached: SPOT_DIRECTIONS around it, leaving SPOT_MARGIN (m) between the
# held object's outline and the top's edge, each upright and unleaned, with two turns.
SPOT_DIRECTIONS = 6
SPOT_MARGIN = 0.012
SPOT_MIN = 0.01  # m of slack below which only the centre is tried
SPOT_TURNS = (0.0, math.pi)
HOVER_GAP = 0.02  # m between the lowest point of object and fingers and the target's top
PAST_TOP = 0.03  # m the descent may go below where the target's top would meet the object
HAND_GAP = 0.005  # m the hand stops short of anything but the held object on the way down
DESCENT_SPEED = 0.25  # share of the arm's speed limits on the way down
LOAD_SHARE = 0.5  # share of its weight the held object's contacts must carry to stop
RELEASE_OPEN = 0.35  # rad the fingers open by at most to let go
SLOW_STEPS = 4  # steps of it for tall or narrow objects and inside containers, until free
RELEASE_WAIT = 0.3  # s waited after letting go, so the object settles before the hand backs off
NARROW = 0.045  # m: objects narrower than this are let go slowly


@dataclass(frozen=True)
class Hover:
    """A pose to hover the held object over the target: the hand's position (3,) and orientation
    (4,), its joint angles (6,), the joint path there from where the arm is, and how far (m) the
    hand may then go straight down."""

    position: np.ndarray
    orientation: np.ndarray
    q: np.ndarray
    path: np.ndarray
    depth: float


def _spots(world: World, held: ObjectSpec, target: ObjectSpec) -> list[np.ndarray]:
    """Points (x, y) to hover the held object's centre over, best first: the target's centre,
    then, on a flat top wider than the held object, a ring of points where the circle round the
    held object's outline stays SPOT_MARGIN inside the top's inscribed circle."""
    t_pos, _ = world.object_pose(target.id)
    spots = [t_pos[:2].copy()]
    if place_relation(target.category) != ON:
        return spots
    slack = 0.5 * min(target.dims[:2]) - outline_radius(held) - SPOT_MARGIN
    if slack < SPOT_MIN:
        return spots
    towards_robot = math.atan2(-t_pos[1], -t_pos[0])
    for k in range(SPOT_DIRECTIONS):
        angle = towards_robot + k * 2 * math.pi / SPOT_DIRECTIONS
        spots.append(t_pos[:2] + slack * horizontal(angle)[:2])
    return spots


def _uprights(held: ObjectSpec, obj_R: np.ndarray) -> list[tuple[float, ...]]:
    """Rotations (quaternions) of hand and object tried: as held, and the one that stands the
    object upright again (first for objects that stand: a grip may let a cup swing)."""
    up = obj_R[:, 2]
    axis = np.cross(up, (0.0, 0.0, 1.0))
    uprights: list[tuple[float, ...]] = [(0.0, 0.0, 0.0, 1.0)]
    if np.linalg.norm(axis) > math.sin(math.radians(2)):
        angle = math.acos(float(np.clip(up[2], -1.0, 1.0)))
        level = p.getQuaternionFromAxisAngle((axis / np.linalg.norm(axis)).tolist(), angle)
        if held.category in STANDING:
            uprights.insert(0, level)
        else:
            uprights.append(level)
    return uprights


def is_slender(spec: ObjectSpec) -> bool:
    """Tall for its width, or narrow: such objects go down unleaned and are let go slowly."""
    width = min(spec.dims[:2])
    return (spec.category in STANDING and spec.dims[2] > TALL * width) or width < NARROW


def hover_poses(
    world: World,
    arm: Arm,
    kin: Kinematics,
    transit: Transit,
    held: ObjectSpec,
    target: ObjectSpec,
    offset: Attached,
    max_blocked: int,
) -> Iterator[Hover | NoWay]:
    """Hover poses over the target that IK reaches and a free way leads to, best first; why not
    (NoWay) for each option that has none, until max_blocked ways were found blocked. The object's
    and the fingers' lowest points are HOVER_GAP above the target's top."""
    q_now = arm.q()
    ee_pos, ee_orn = arm.ee_pose()
    obj_pos, obj_orn = world.object_pose(held.id)
    obj_R = np.array(p.getMatrixFromQuaternion(obj_orn.tolist())).reshape(3, 3)
    t_pos, _ = world.object_pose(target.id)
    t_lo, t_hi = world.aabb(target.id)
    rel = ee_pos - obj_pos
    # Corners of the fingers' boxes about the object's centre, and the held object's own box as
    # it hangs (the world AABB of a tilted object is far larger than it).
    fingers = [
        p.getAABB(arm.body, j, physicsClientId=world.client)
        for j in arm.joints.fingers + arm.joints.tips
    ]
    corners = [
        np.array(
            [[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])]
        )
        - obj_pos
        for lo, hi in fingers
    ]
    own = local_corners(held) @ obj_R.T
    azimuth = math.atan2(t_pos[1], t_pos[0])
    turn0 = azimuth - math.atan2(obj_pos[1], obj_pos[0])
    tangent = horizontal(azimuth + math.pi / 2)
    inside = place_relation(target.category) == IN
    leans = PLACE_LEANS[:1] if is_slender(held) and inside else PLACE_LEANS
    spots = _spots(world, held, target)
    uprights = _uprights(held, obj_R)
    options = [
        (spots[0], up, tilt, turn) for up in uprights for tilt in leans for turn in PLACE_TURNS
    ]
    options += [(spot, uprights[0], 0.0, turn) for spot in spots[1:] for turn in SPOT_TURNS]
    top = float(t_hi[2])
    # Down to where the object's bottom would reach the target's floor (its box's bottom) and a
    # little past it: the target stops it first.
    depth = HOVER_GAP + (top - float(t_lo[2]) if inside else 0.0) + PAST_TOP
    blocked = 0
    for spot, upright, tilt, dturn in options:
        if blocked >= max_blocked:
            return
        lean = p.getQuaternionFromAxisAngle(tangent.tolist(), -tilt)
        turn = p.getQuaternionFromEuler((0.0, 0.0, turn0 + dturn))
        _, rot = p.multiplyTransforms((0, 0, 0), turn, (0, 0, 0), upright)
        _, rot = p.multiplyTransforms((0, 0, 0), lean, (0, 0, 0), rot)
        R = np.array(p.getMatrixFromQuaternion(rot)).reshape(3, 3)
        low = min(float((c @ R.T)[:, 2].min()) for c in (own, *corners))
        goal = np.array([spot[0], spot[1], top + HOVER_GAP - low])
        _, orn_t = p.multiplyTransforms((0, 0, 0), rot, (0, 0, 0), ee_orn.tolist())
        hover, orn = goal + R @ rel, np.array(orn_t)
        q_hover = kin.ik(hover, orn, seed=q_now, random_seeds=4)
        if q_hover is None:
            yield NoWay("out of reach")
            continue
        path = transit.to(q_now, hover, orn, q_hover, world.obstacles(held.id), offset)
        if isinstance(path, NoWay):
            blocked += 1
            yield path
            continue
        yield Hover(hover, orn, q_hover, path, depth)


def _pressed(world: World, arm: Arm, held: int, weight: float, others: list[int]) -> bool:
    """Whether the held object rests on something with LOAD_SHARE of its weight, or the hand
    comes within HAND_GAP of anything but it (a rim, a wall): the moment a guarded descent stops.
    The hand stops short of touching, so letting go and backing off do not drag a rim along."""
    body = world.bodies[held]
    up = 0.0
    for pt in p.getContactPoints(bodyA=body, physicsClientId=world.client):
        # normalOnB (pt[7]) points from B towards A, the held object (pybullet quickstart guide).
        if pt[2] != arm.body:
            up += pt[9] * pt[7][2]
    if up >= LOAD_SHARE * weight:
        return True
    return any(
        pt[3] != -1
        for other in others
        for pt in p.getClosestPoints(arm.body, other, HAND_GAP, physicsClientId=world.client)
    )


def _descent(arm: Arm, hover: Hover) -> np.ndarray | None:
    """The straight way down from the hover pose, as deep as the arm reaches (the full depth, or
    two thirds, or a third of it; none at all: the object is let go where it hovers)."""
    for share in (1.0, 0.66, 0.33, 0.0):
        down = hover.position - np.array([0.0, 0.0, share * hover.depth])
        path = arm.line(arm.q(), hover.position, down, hover.orientation)
        if path is not None:
            return path
    return None


def guarded_release(
    world: World, arm: Arm, transit: Transit, held: ObjectSpec, target: int, hover: Hover,
    back_distance: float,
) -> str | None:  # fmt: skip
    """Moves to the hover pose, lowers the object until something takes its weight, lets go and
    backs off where IK allows; None, or why it could not go down (the arm then stays there)."""
    arm.move(hover.path)
    down = _descent(arm, hover)
    if down is None:
        return "cannot reach down over it"
    weight = p.getDynamicsInfo(world.bodies[held.id], -1, physicsClientId=world.client)[0] * 9.81
    others = world.obstacles(held.id)
    arm.move_until(down, lambda: _pressed(world, arm, held.id, weight, others), DESCENT_SPEED)
    arm.hold(int(0.1 / arm.dt))
    # Only the proximal joints open: straightening the distal ones as well hooked light,
    # tapered objects (a large cup) on the tips, and the hand carried them off again.
    tips = p.getJointStates(arm.body, list(arm.joints.tips), physicsClientId=world.client)
    distal = float(np.mean([state[0] for state in tips]))
    start = float(arm.fingers().min())
    inside = place_relation(world.spec(target).category) == IN
    steps = SLOW_STEPS if is_slender(held) or inside else 1
    body = world.bodies[held.id]
    target_body = world.bodies[target]
    for k in range(1, steps + 1):
        arm.move_fingers(max(0.0, start - RELEASE_OPEN * k / steps), distal)
        if inside and p.getContactPoints(arm.body, target_body, physicsClientId=world.client):
            # Opened onto a container's wall or rim: back by a step, so backing off drags nothing.
            arm.move_fingers(max(0.0, start - RELEASE_OPEN * (k - 1) / steps), distal)
            break
        if not p.getContactPoints(arm.body, body, physicsClientId=world.client):
            break
    arm.hold(int(RELEASE_WAIT / arm.dt))
    back = transit.back_off(back_distance, held.id, target)
    if back is not None:  # else the way home starts from here (`sim.skills.Robot.home`)
        arm.move(back)
    return None
