"""The guarded release of a place (`sim.place` plans the hover poses): `guarded_release` runs one
on the arm. At the hover the hand turns about the held object by as far as it leans
(`_stand_up`); into a container, and on the table (`sim.put_down`, where the spot is the point),
the way down then goes aside by as far as the object's base hangs from the spot (`_aim`): there
it stands on its base. Onto a top (a plate, a box, a can) it goes straight down: what is wider
than a top balances on it by its centre (dev pairs: a box aimed by its base knocked a block
over). Down slowly until the held object presses on something (the force its contacts carry
reaches LOAD_SHARE of its weight) or the hand comes within HAND_GAP of anything else; then the
fingers open (by small steps where the object is tall or narrow, or goes into a container; there
each finger no further than where it touches the wall, the hand rising a little while the object
is still in them, `_let_go`), then, for an object standing taller than wide held from the front
and unless they met such a wall, go on opening until fully open or they touch anything new (so
that drawing back catches nothing), and the hand backs off. There is no table of release
heights: the descent stops where the object meets the target, whether that is a plate's top, a
bowl's floor or a cup's opening, and `sim.rehearsal` judges the outcome before the arm moves for
real. Positions are world metres, quaternions x y z w, angles rad.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pybullet as p

from sim.motion import Arm
from sim.objects import ObjectSpec
from sim.place import CANNOT_DESCEND, Hover, is_slender
from sim.support import IN, place_relation, stands_tall
from sim.transit import Transit, approach_axis
from sim.world import World

HAND_GAP = 0.005  # m the hand stops short of anything but the held object on the way down
DESCENT_SPEED = 0.25  # share of the arm's speed limits on the way down
LOAD_SHARE = 0.5  # share of its weight the held object's contacts must carry to stop
RELEASE_OPEN = 0.35  # rad the fingers open by at most to let go
SLOW_STEPS = 4  # steps of it for tall or narrow objects and inside containers, until free
FROM_FRONT = 0.7  # |z| of the approach axis below which a grip is from the front (transit's)
CLEAR_STEPS = 4  # steps by which the fingers then open the rest of the way (`_open_clear`)
# Inside a container, where a finger met the wall and the object is still in the fingers: the
# hand rises by RISE_STEP m at a time, at most RISE_STEPS times, opening on (`_let_go`).
RISE_STEP = 0.005
RISE_STEPS = 6
RELEASE_WAIT = 0.3  # s waited after letting go, so the object settles before the hand backs off
LEVEL_MIN = math.radians(5)  # rad a held object may lean at the hover before it is stood up
OFF_CENTRE = 0.1  # rad between the fingers' angles beyond which a grip holds the object off-centre
# m: the descent goes aside to the spot when the object's base hangs further from it than AIM_MIN
# when the hand hovers there, but no further than AIM_MAX (`_aim`)
AIM_MIN = 0.002
AIM_MAX = 0.04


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


def _descent(arm: Arm, hover: Hover, shift: np.ndarray | None = None) -> np.ndarray | None:
    """The straight way down from the hover pose, as deep as the arm reaches (the full depth, or
    two thirds, or a third of it; none at all: the object is let go where it hovers), ending
    `shift` (m, (3,)) aside where given (`_aim`), else straight down."""
    shifts = [np.zeros(3)] if shift is None else [shift, np.zeros(3)]
    for share in (1.0, 0.66, 0.33, 0.0):
        for aside in shifts:
            down = hover.position + aside - np.array([0.0, 0.0, share * hover.depth])
            path = arm.line(arm.q(), hover.position, down, hover.orientation)
            if path is not None:
                return path
    return None


def _stand_up(world: World, arm: Arm, held: ObjectSpec, hover: Hover) -> Hover:
    """The hover pose after the hand turned about the held object's centre by as much as the
    object leans from upright, where that is more than LEVEL_MIN (a ball is the same any way
    up), so that it goes down standing straight: the plan stood it up from how it hung before
    the arm moved, and on the way it swung in the fingers (dev pairs: a box held from above
    hovered 12-28 degrees over, and knocked a block it went onto over). The object turns in the
    fingers too, so it then leans about half as much or less. Where the arm cannot turn so, the
    hover as it was."""
    pos, orn = world.object_pose(held.id)
    up = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 2]
    lean = math.acos(min(1.0, float(up[2])))
    if held.category == "ball" or lean <= LEVEL_MIN:
        return hover
    axis = np.cross(up, (0.0, 0.0, 1.0))
    turn = p.getQuaternionFromAxisAngle((axis / np.linalg.norm(axis)).tolist(), lean)
    ee_pos, ee_orn = arm.ee_pose()
    R = np.array(p.getMatrixFromQuaternion(turn)).reshape(3, 3)
    position = pos + R @ (ee_pos - pos)
    orientation = np.array(p.multiplyTransforms((0, 0, 0), turn, (0, 0, 0), ee_orn.tolist())[1])
    path = arm.glide(arm.q(), (ee_pos, ee_orn), (position, orientation))
    if path is None:
        return hover
    arm.move(path)
    return replace(hover, position=position, orientation=orientation, q=arm.q())


def _aim(world: World, held: ObjectSpec, hover: Hover) -> np.ndarray | None:
    """How far (m, (3,)) the descent must go aside for the object's base (the middle of its
    bottom face, where its centre will be once it stands; a ball's centre) to come down on the
    spot: the hover pose was planned from how it hung in the fingers before the arm moved, and
    a ball rolls, a box slips, a cup held from above swings in them on the way (by 1-3 cm;
    dev pairs: a cup held from above hovered 1-5 cm off a bowl's floor and fell over on its
    sloped wall in every rehearsal). None when the base hangs within AIM_MIN of the spot, or
    further than AIM_MAX from it (held some other way than was planned: the descent goes
    straight down)."""
    pos, orn = world.object_pose(held.id)
    if held.category != "ball":  # its base, under its centre once it stands on it
        R = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
        pos = pos - 0.5 * held.dims[2] * R[:, 2]
    off = np.asarray(hover.spot, float)[:2] - pos[:2]
    if not AIM_MIN < float(np.linalg.norm(off)) <= AIM_MAX:
        return None
    return np.array([off[0], off[1], 0.0])


def guarded_release(
    world: World, arm: Arm, transit: Transit, held: ObjectSpec, target: int | None, hover: Hover,
    back_distance: float,
) -> str | None:  # fmt: skip
    """Moves to the hover pose, lowers the object until something takes its weight, lets go and
    backs off where IK allows; None, or why it could not go down (the arm then stays there).
    target: the object it goes on or in, None for the table."""
    arm.move(hover.path)
    hover = _stand_up(world, arm, held, hover)  # it swung in the fingers on the way
    stands_on_base = target is None or place_relation(world.spec(target).category) == IN
    down = _descent(arm, hover, _aim(world, held, hover) if stands_on_base else None)
    if down is None:
        return CANNOT_DESCEND
    weight = p.getDynamicsInfo(world.bodies[held.id], -1, physicsClientId=world.client)[0] * 9.81
    others = world.obstacles(held.id)
    arm.move_until(down, lambda: _pressed(world, arm, held.id, weight, others), DESCENT_SPEED)
    arm.hold(int(0.1 / arm.dt))
    # Only the proximal joints open: straightening the distal ones as well hooked light,
    # tapered objects (a large cup) on the tips, and the hand carried them off again.
    tips = p.getJointStates(arm.body, list(arm.joints.tips), physicsClientId=world.client)
    distal = float(np.mean([state[0] for state in tips]))
    if target is None:
        # On the table nothing holds the object in place: neither tip may close further while
        # the hand opens (the mean of the two closed one onto a light cup and kicked it 2 cm).
        distal = float(min(state[0] for state in tips))
    # Both fingers open from the more open one's angle; where the object is held off-centre (one
    # finger OFF_CENTRE further closed) over a target, each from its own: from the other's angle
    # the closed one swept into the wall of the bowl it went into (a 4.6 cm ball, the bowl pushed
    # 2 cm). On the table, as before: a bottle set down to be taken again slid 3 cm otherwise.
    start = arm.fingers()
    if float(start.max() - start.min()) <= OFF_CENTRE or target is None:
        start = np.full(2, float(start.min()))
    inside = target is not None and place_relation(world.spec(target).category) == IN
    steps = SLOW_STEPS if is_slender(held) or inside or target is None else 1
    body = world.bodies[held.id]
    target_body = world.bodies[target] if target is not None else world.table_body
    walled = _let_go(world, arm, body, target_body if inside else None, start, distal, steps)
    # From the front (the hand backs off along a horizontal approach) a tall object's far side
    # lies inside the fingers' reach: they open on before the hand draws back (`_open_clear`).
    from_front = abs(float(approach_axis(arm.ee_pose()[1])[2])) < FROM_FRONT
    if not walled and stands_tall(held) and from_front:
        _open_clear(world, arm, body, distal)
    arm.hold(int(RELEASE_WAIT / arm.dt))
    back = transit.back_off(back_distance, held.id, *(() if target is None else (target,)))
    if back is not None:  # else the way home starts from here (`sim.skills.Robot.home`)
        arm.move(back)
    return None


def _let_go(
    world: World, arm: Arm, body: int, wall: int | None, start: np.ndarray, distal: float,
    steps: int,
) -> bool:  # fmt: skip
    """Opens the fingers from `start` (rad, one each) by RELEASE_OPEN in `steps` steps, until
    they no longer touch the object (pybullet body `body`). Inside a container (body `wall`), a
    finger that touches its wall or rim goes back by a step and stops there, so that backing off
    drags nothing, while the other opens on; where the object still touches the fingers then,
    the hand rises by RISE_STEP at a time (at most RISE_STEPS), each finger opening by a step
    more wherever that touches no wall: the wall flares outwards above. Stopping at the first
    touch and backing off left tapered cups wedged between fingertips and a bowl's wall, lifted
    out again with the hand (dev pairs, seeds 33 and 69). Whether a finger met the wall."""
    angles = np.asarray(start, float).copy()
    moving = np.ones(2, bool)
    links = arm.finger_links()

    def open_to(goal: np.ndarray) -> np.ndarray:
        """Fingers moved towards `goal`; any that then touches the wall goes back (the mask)."""
        nonlocal angles
        before, angles = angles, goal
        arm.move_fingers(angles, distal)
        if wall is None:
            return np.zeros(2, bool)
        touched = {pt[3] for pt in p.getContactPoints(arm.body, wall, physicsClientId=world.client)}
        hit = np.array([bool(touched & links[0]), bool(touched & links[1])])
        if hit.any():
            angles = np.where(hit, before, angles)
            arm.move_fingers(angles, distal)
        return hit

    def held() -> bool:
        return bool(p.getContactPoints(arm.body, body, physicsClientId=world.client))

    for k in range(1, steps + 1):
        moving &= ~open_to(
            np.where(moving, np.maximum(0.0, start - RELEASE_OPEN * k / steps), angles)
        )
        if not moving.any() or not held():
            break
    walled = not bool(moving.all())
    for _ in range(RISE_STEPS if walled else 0):
        if not held():
            break
        pos, orn = arm.ee_pose()
        up = arm.line(arm.q(), pos, pos + np.array([0.0, 0.0, RISE_STEP]), orn)
        if up is None:
            break
        arm.move(up)
        open_to(np.maximum(0.0, angles - RELEASE_OPEN / steps))
    return walled


def _open_clear(world: World, arm: Arm, body: int, distal: float) -> None:
    """After the release's own steps, unless they met a container's wall, the fingers that let go
    of an object standing taller than wide (`sim.support.stands_tall`: a bottle, a can, a cup, a
    mug; pybullet body `body`) held from the front go on opening, by CLEAR_STEPS steps, until
    fully open or until a link touches anything but that object that it did not touch before
    (then back by a step), so that drawing back along the approach does not catch it: the tips
    reach round its far side, and barely off a bottle they pulled it along (still caught in the
    gripper, or over), and a can still touched them after RELEASE_OPEN and was dragged off the
    table. Others are let go as before: opened so, fingers pushed a rim-held bowl 2 cm, and from
    above swept a light cup off a can's top."""

    def touched() -> set[tuple[int, int]]:  # (body, link) pairs but those with the object
        points = p.getContactPoints(bodyA=arm.body, physicsClientId=world.client)
        return {(pt[2], pt[3]) for pt in points if pt[2] != body}

    start, already = arm.fingers(), touched()  # (a link resting on the table may stay there)
    for k in range(1, CLEAR_STEPS + 1):
        arm.move_fingers(np.maximum(0.0, start * (1.0 - k / CLEAR_STEPS)), distal)
        if touched() - already:
            arm.move_fingers(np.maximum(0.0, start * (1.0 - (k - 1) / CLEAR_STEPS)), distal)
            return
