"""Placing the way real arms place: hover the held object just above the target, lower it until
the target takes its weight, let go, back off.

`hover_poses` plans where the hand may hover (planning only: IK and collision checks), best
first; `sim.release.guarded_release` runs one on the arm (down until the target takes the
object's weight, let go, back off). Over a target that holds something taller than its top, only
hovers from which the arm reaches straight down to that top are planned.
A target that already holds objects (`sim.support.contents`: a set put in one by one) is hovered
over, on a flat top, at the free point farthest from what is there with the object wholly on the
top (the top's own shape: a box's rectangle), in a container at the free point of its opening
nearest its centre, or where none is free, at the point farthest from what is there; the first
of a set goes where it leaves the most room for the next. `hovers_over` serves the table too
(`sim.put_down`).
Positions are world metres, quaternions x y z w, angles rad.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.grasps import horizontal
from sim.mico import Kinematics
from sim.motion import Arm, Attached
from sim.objects import ROUND, ObjectSpec, local_corners
from sim.support import (
    IN,
    ON,
    STANDING,
    contents,
    inner_radius,
    outline_radius,
    place_relation,
)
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
BESIDE_DIRECTIONS = 12  # around a flat top that holds something already
SPOT_MARGIN = 0.012
SPOT_MIN = 0.01  # m of slack below which only the centre is tried
SPOT_TURNS = (0.0, math.pi)
# Around what a target already holds: rings at these shares of the slack, and the margin (m) the
# held object's outline keeps from the outlines of what is there.
SPOT_RINGS = (1.0, 0.5)
CONTENTS_MARGIN = 0.005
# m between the outlines of two objects set side by side on a top, for the fingers of the second
FINGER_CLEARANCE = 0.02
# On a flat top that holds something, one more ring: the held object's centre this share of its
# outline's radius inside the top's edge (it stands there, centre well over the top; two 6.6 cm
# cans side by side on a 19 cm plate need it).
BESIDE_SHARE = 0.5
HOVER_GAP = 0.02  # m between the lowest point of object and fingers and the target's top
PAST_TOP = 0.03  # m the descent may go below where the target's top would meet the object
NARROW = 0.045  # m: objects narrower than this are let go slowly
CANNOT_DESCEND = "cannot reach down over it"  # why a hover has no way down


TopPose = tuple[np.ndarray, np.ndarray]  # a target's position (3,) and quaternion (4,)


@dataclass(frozen=True)
class Hover:
    """A pose to hover the held object over the target: the hand's position (3,) and orientation
    (4,), its joint angles (6,), the joint path there from where the arm is, how far (m) the
    hand may then go straight down, and the point (x, y) the object's centre hovers over."""

    position: np.ndarray
    orientation: np.ndarray
    q: np.ndarray
    path: np.ndarray
    depth: float
    spot: np.ndarray


def top_points(
    target: ObjectSpec, pose: TopPose, inset: float, directions: int = BESIDE_DIRECTIONS
) -> list[np.ndarray]:
    """Points (x, y) of a flat top over which a centre stays `inset` (m) inside the top's edge,
    its shape as it stands (a round top's circle, a box's rectangle turned as the box is): the
    centre, and for a round top rings at the full and half the slack in `directions` directions
    (the first towards the robot), for a rectangle a 5 x 5 grid over the shrunk rectangle.
    Empty when no point is that far inside."""
    t_pos, t_orn = pose
    centre = np.asarray(t_pos, float)[:2].copy()
    if target.category in ROUND:
        slack = 0.5 * target.dims[0] - inset
        if slack < 0.0:
            return []
        points = [centre]
        if slack >= SPOT_MIN:
            towards_robot = math.atan2(-t_pos[1], -t_pos[0])
            for share in (1.0, 0.5):
                for k in range(directions):
                    angle = towards_robot + k * 2 * math.pi / directions
                    points.append(centre + share * slack * horizontal(angle)[:2])
        return points
    ax, ay = 0.5 * target.dims[0] - inset, 0.5 * target.dims[1] - inset
    if ax < 0.0 or ay < 0.0:
        return []
    R = np.array(p.getMatrixFromQuaternion(t_orn.tolist())).reshape(3, 3)[:2, :2]
    xs = np.linspace(-ax, ax, 5) if ax >= SPOT_MIN else np.zeros(1)
    ys = np.linspace(-ay, ay, 5) if ay >= SPOT_MIN else np.zeros(1)
    grid = sorted(((x, y) for x in xs for y in ys), key=lambda v: math.hypot(*v))
    return [centre + R @ np.array(v) for v in grid]


def _spots(
    world: World, held: ObjectSpec, target: ObjectSpec, after: Sequence[ObjectSpec] = ()
) -> list[np.ndarray]:
    """Points (x, y) to hover the held object's centre over, best first: the target's centre,
    then, on a flat top wider than the held object, a ring of points where the circle round the
    held object's outline stays SPOT_MARGIN inside the top's inscribed circle. Where the target
    already holds objects or others are to follow (a set put on it one by one), a flat top's
    every point where the circle round the held body (`body_radius`: a mug's handle may reach
    over the edge) stays SPOT_MARGIN inside its edge, its own shape (`top_points`: a box's
    rectangle, not its inscribed circle), and where it holds some, also those where the body's
    centre is BESIDE_SHARE of its radius inside the edge wherever the top is wider than the body
    along its longest side (a box's length, not its width); a container's opening gets
    rings inside it. Of the points where the held outline keeps CONTENTS_MARGIN from what is
    there, on a flat top those wholly on it come first, each as far from what is there as the
    top allows, in a container the nearest its centre; then the rest, farthest from what is there
    first. When objects are to follow onto a flat top (`after`, the next one first), the spots
    that leave room for the next (`leaves_room`) come first: on an empty top the farthest from
    the robot first, so that the next is set down on the near side without reaching over this
    one, and where none does, those that leave the most; beside what the top holds, among the
    free spots."""
    pose = world.object_pose(target.id)
    t_pos = pose[0]
    spots = [t_pos[:2].copy()]
    items = contents(world, target.id, held.id)
    relation = place_relation(target.category)
    radius = outline_radius(held)
    if relation is None:
        return spots
    whole: set[tuple[float, ...]] = set()  # spots (x, y) with the held body wholly on a top
    if relation == ON and (items or after):
        body = body_radius(held)  # a mug's handle may reach out over the edge
        spots = top_points(target, pose, body + SPOT_MARGIN) or spots
        whole = {tuple(s) for s in spots}
        # Beside what the top holds, the object may hang over its edge by half its radius,
        # where the top is wider than it along its longest side (a box's length).
        slack = 0.5 * max(target.dims[:2]) - body - SPOT_MARGIN
        if items and slack >= SPOT_MIN:
            spots += top_points(target, pose, BESIDE_SHARE * body)[1:]
    else:
        if relation == ON:
            slack = 0.5 * min(target.dims[:2]) - radius - SPOT_MARGIN
            rings: tuple[float, ...] = (1.0,)
        else:
            slack = inner_radius(target, 0.5 * target.dims[2]) - radius - SPOT_MARGIN
            rings = () if not items else SPOT_RINGS
        if slack >= SPOT_MIN:
            towards_robot = math.atan2(-t_pos[1], -t_pos[0])
            for share in rings:
                for k in range(SPOT_DIRECTIONS):
                    angle = towards_robot + k * 2 * math.pi / SPOT_DIRECTIONS
                    spots.append(t_pos[:2] + share * slack * horizontal(angle)[:2])
    nxt = after[0] if after and relation == ON else None
    if nxt is not None and not items:
        ahead = [s for s in spots if leaves_room(s, pose, held, target, nxt)]
        ahead.sort(key=lambda s: -float(np.linalg.norm(s)))  # the robot's base is the origin
        rest = [s for s in spots if not leaves_room(s, pose, held, target, nxt)]
        rest.sort(
            key=lambda s: (
                -round(room_left(s, pose, held, target, nxt), 4),
                -float(np.linalg.norm(s)),
            )
        )
        return ahead + rest
    if not items:
        return spots
    others = [
        (np.asarray(world.object_position(i))[:2], outline_radius(world.spec(i))) for i in items
    ]

    def room(spot: np.ndarray) -> float:
        return min(float(np.linalg.norm(spot - c)) - r for c, r in others) - radius

    def blocks_next(s: np.ndarray) -> bool:  # leaves no room for the next of a set
        return nxt is not None and not leaves_room(s, pose, held, target, nxt)

    def hangs(s: np.ndarray) -> bool:  # over a flat top's edge
        return relation == ON and tuple(s) not in whole

    free = [s for s in spots if room(s) >= CONTENTS_MARGIN]
    if relation == ON:
        free.sort(key=lambda s: (blocks_next(s), hangs(s), -room(s)))
    else:
        free.sort(key=lambda s: (blocks_next(s), float(np.linalg.norm(s - t_pos[:2]))))
    return free + sorted((s for s in spots if room(s) < CONTENTS_MARGIN), key=room, reverse=True)


def body_radius(spec: ObjectSpec) -> float:
    """m: the radius of the circle round the object's body seen from above (`outline_radius`
    without a mug's handle, which may reach out over a top's edge: the body stands on the top)."""
    if spec.category in ROUND:
        return 0.5 * spec.dims[0]
    return outline_radius(spec)


def room_left(
    spot: np.ndarray, pose: TopPose, held: ObjectSpec, target: ObjectSpec, nxt: ObjectSpec
) -> float:
    """m between the outlines of the held object, its centre at `spot` on the flat top of
    `target` (standing at `pose`), and object `nxt` set wholly on the top (its body
    SPOT_MARGIN inside the edge) as far from it as the top allows; -inf where `nxt` fits nowhere
    on the top."""
    points = top_points(target, pose, body_radius(nxt) + SPOT_MARGIN)
    if not points:
        return -math.inf
    far = max(float(np.linalg.norm(q - spot)) for q in points)
    return far - outline_radius(held) - outline_radius(nxt)


def leaves_room(
    spot: np.ndarray, pose: TopPose, held: ObjectSpec, target: ObjectSpec, nxt: ObjectSpec
) -> bool:
    """Whether, with the held object's centre at `spot` on the flat top of `target` (at `pose`),
    object `nxt` can still stand wholly on the top beside it with FINGER_CLEARANCE between their
    outlines (the fingers that hold `nxt` go down there)."""
    return room_left(spot, pose, held, target, nxt) >= FINGER_CLEARANCE


def _uprights(held: ObjectSpec, obj_R: np.ndarray) -> list[tuple[float, ...]]:
    """Rotations (quaternions) of hand and object tried: as held, and the one that stands the
    object upright again (first for objects that stand: a grip may let a cup swing); a ball,
    the same any way up, only as held (turned "upright", the hand took it a way no hover was
    planned for, and it shifted in the fingers)."""
    up = obj_R[:, 2]
    axis = np.cross(up, (0.0, 0.0, 1.0))
    uprights: list[tuple[float, ...]] = [(0.0, 0.0, 0.0, 1.0)]
    if held.category != "ball" and np.linalg.norm(axis) > math.sin(math.radians(2)):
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
    after: Sequence[ObjectSpec] = (),
) -> Iterator[Hover | NoWay]:
    """Hover poses over the target that IK reaches and a free way leads to, best first; why not
    (NoWay) for each option that has none, until max_blocked ways were found blocked by a body
    (not counted: options with no way that keeps the held object upright, and hover poses that
    touch something themselves, `NoWay.at_goal`). The object's
    and the fingers' lowest points are HOVER_GAP above the target's top; `after`: the objects to
    follow onto it (`_spots`)."""
    t_lo, t_hi = world.aabb(target.id)
    inside = place_relation(target.category) == IN
    leans = PLACE_LEANS[:1] if is_slender(held) and inside else PLACE_LEANS
    # Above the target's top, and above whatever it holds already (a can standing in a bowl).
    items = contents(world, target.id, held.id)
    top = max([float(t_hi[2])] + [float(world.aabb(i)[1][2]) for i in items])
    # Down to where the object's bottom would reach the target's floor (its box's bottom), or its
    # top, and a little past it: the target (or what it holds) stops it first.
    depth = HOVER_GAP + top - float(t_lo[2] if inside else t_hi[2]) + PAST_TOP
    spots = _spots(world, held, target, after)
    spots_args = (spots, top, depth, leans, max_blocked)
    # Above something taller than its top, the hand must reach straight down to its top at least.
    reach = top - float(t_hi[2])
    return hovers_over(world, arm, kin, transit, held, offset, *spots_args, reach=reach)


def hovers_over(
    world: World, arm: Arm, kin: Kinematics, transit: Transit, held: ObjectSpec, offset: Attached,
    spots: list[np.ndarray], top: float, depth: float, leans: tuple[float, ...], max_blocked: int,
    uprights_first: bool = True, reach: float = 0.0,
) -> Iterator[Hover | NoWay]:  # fmt: skip
    """Hover poses with the held object's centre over each spot (x, y), best first, its and the
    fingers' lowest points HOVER_GAP above `top` (m): over the first spot every upright, lean and
    turn (every lean and turn of one upright before the next; with uprights_first False, both
    uprights of each lean and turn in turn), over the others the grip's own upright with
    SPOT_TURNS; `depth` (m) how far the hand may go down from there, and must, straight down, by
    `reach` (m) at least (over a plate that holds a tall bottle, near the robot's base, the arm
    reached a third of the way down and let the next bottle go 18 cm above the plate: bench
    --beyond seed 73, it fell off the table in every rehearsal). NoWay for each option that has
    none, until max_blocked were found blocked."""
    q_now = arm.q()
    ee_pos, ee_orn = arm.ee_pose()
    obj_pos, obj_orn = world.object_pose(held.id)
    obj_R = np.array(p.getMatrixFromQuaternion(obj_orn.tolist())).reshape(3, 3)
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
    azimuth = math.atan2(spots[0][1], spots[0][0])
    turn0 = azimuth - math.atan2(obj_pos[1], obj_pos[0])
    tangent = horizontal(azimuth + math.pi / 2)
    uprights = _uprights(held, obj_R)
    options = [
        (spots[0], up, tilt, turn) for up in uprights for tilt in leans for turn in PLACE_TURNS
    ]
    if not uprights_first:
        options = [
            (spots[0], up, tilt, turn) for tilt in leans for turn in PLACE_TURNS for up in uprights
        ]
    options += [(spot, uprights[0], 0.0, turn) for spot in spots[1:] for turn in SPOT_TURNS]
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
        if reach > 0 and arm.line(q_hover, hover, hover - np.array([0, 0, reach]), orn) is None:
            yield NoWay(CANNOT_DESCEND)
            continue
        path = transit.to(q_now, hover, orn, q_hover, world.obstacles(held.id), offset)
        if isinstance(path, NoWay):
            # an upright way not found, or a hover pose that touches something, is cheap to find
            blocked += path.blocked_by is not None and not path.at_goal
            yield path
            continue
        yield Hover(hover, orn, q_hover, path, depth, np.asarray(spot, float).copy())
