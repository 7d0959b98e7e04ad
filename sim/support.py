"""What rests on what: whether a placed object is really on or in its target.

    before = poses(world)                      # every object's pose before the place
    ...                                        # the arm puts object 3 on object 5
    verdict = check_support(world, 3, 5, before)
    print(verdict.ok, verdict.reason)          # False, "it fell onto the table"

A place is honest when the object is held up by the target (the contact forces that carry its
weight come from the target, or from objects that themselves rest on the target; not from the
table or a third object), its centre lies inside the target's real footprint (from the target's
dims and pose: a box's rectangle, a round object's circle), inside a container's inner wall with
its bottom between the floor and the rim, the target was not pushed (under MAX_SHIFT) or tipped
(under MAX_TILT) on the way, and an object that stands (cup, mug, bowl, bottle, can) still stands.

Targets have a kind (`place_relation`): containers hold things "in", flat-topped objects "on";
a ball or a bottle holds nothing, nor does a top much narrower than the object (a bowl on a
can), and `refusal` says so before the arm moves. A target may already hold objects (a set put
in one by one): what rests on those, down to the target, rests on the target (`contents`).
A target that holds objects already takes one more only where there is room (`no_room`: side by
side across a container's opening, a tall one's base beside the others' on its floor, footprints
within a top's area); `set_refusal` asks it of a whole set before the first is moved.
`check_on_table` judges an object put down on the table ("put it back") the same way: the table
carries it, it stands as it stood, where it was put. Positions are world metres, quaternions
x y z w, angles rad, forces N.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.objects import CATEGORIES, MUG_HANDLE_REACH, ROUND, VESSELS, ObjectSpec, footprint
from sim.world import World

IN, ON = "in", "on"
# What each category does with something put on it; None: it cannot hold anything.
PLACE_RELATIONS: dict[str, str | None] = {
    "cup": IN,
    "mug": IN,
    "bowl": IN,
    "plate": ON,
    "box": ON,
    "block": ON,
    "can": ON,
    "ball": None,
    "bottle": None,
}
assert set(PLACE_RELATIONS) == set(CATEGORIES)

MAX_SHIFT = 0.015  # m the target may move during a place
MAX_TILT = math.radians(10)  # rad the target may tip during a place
OVER = math.radians(30)  # a target tipped further than this was knocked over
# Objects that stand on their base: they must still stand (tilt from upright at most this much;
# in a container, where a curved floor or a wall may lean them, at most STANDS_IN).
STANDING = frozenset({"cup", "mug", "bowl", "bottle", "can"})
STANDS_ON = math.radians(20)
STANDS_IN = math.radians(35)
CARRY_SHARE = 0.05  # share of the weight above which a body counts as carrying the object
TARGET_SHARE = 0.9  # share of the weight the target (and what rests on it) must carry
MIN_CARRIED = 0.5  # below this share of its weight carried by contacts, it is not at rest...
REST_DRIFT = 0.0005  # m: ...unless it moved less than this while the forces were measured
TOP_TOLERANCE = 0.006  # m the bottom may sink below a target's top (contact slop, a plate's well)
RIM_TOLERANCE = 0.003  # m: a bottom this near the rim, or above it, rests on the rim
FIT_MARGIN = 0.002  # m kept between an object's outline and a container's inner wall
# A flat top narrower than this share of what is put on it is refused: the object's centre would
# have to land within a fifth of its own width of the top's centre (17 cm bowls held by the rim,
# put on 6 cm cans, fell or knocked the can over in 4 of 4 bench scenes among seeds 0-119).
SUPPORT_SHARE = 0.4
FORCE_STEPS = 12  # simulation steps over which contact forces are averaged
STACK_DEPTH = 3  # objects a chain of carriers may pass through on its way down to the target
TABLE_TOUCH = 0.002  # m: an object this near the table stands on it (contact slop)
PUT_DOWN_TOLERANCE = 0.015  # m an object put down on the table may end from the spot it was put
PLATE_TOP = 0.05  # a plate's collision top, as a fraction of its height above its centre
# The robot keeps a place only with its object's centre this far (m) inside a flat top's edge,
# and only if the check passes again after KEEP_WAIT s (`keeps`).
KEEP_MARGIN = 0.005
KEEP_WAIT = 1.0
ARM_PRESS = 0.25  # share of its weight the arm may press on an object it let go of, any way


@dataclass(frozen=True)
class Pose:
    """An object's pose: position (3,) metres and quaternion (4,) x y z w, world frame."""

    position: np.ndarray
    orientation: np.ndarray


@dataclass(frozen=True)
class Support:
    """The verdict on a place: ok, why not (one clause saying what happened: "it fell onto the
    table"), the target's relation ("in" / "on"), and the share of the object's weight each body
    carries ("table", "the arm", or a scene id as text), averaged over FORCE_STEPS steps."""

    ok: bool
    reason: str | None
    relation: str | None
    carried: Mapping[str, float]


def place_relation(category: str) -> str | None:
    """ "in" for containers (bowl, cup, mug), "on" for plate, box, block and can, None for
    what cannot hold anything (ball, bottle). Unknown categories raise KeyError."""
    return PLACE_RELATIONS[category]


def name(spec: ObjectSpec) -> str:
    """How reasons name an object: "the blue bowl"."""
    return f"the {spec.color} {spec.category}"


def outline_radius(spec: ObjectSpec) -> float:
    """m: the radius about its axis of the smallest circle round the object's outline seen from
    above, handle included (a box's half diagonal)."""
    dx, dy, dz = spec.dims
    if spec.category == "mug":
        return 0.5 * dx + MUG_HANDLE_REACH * dz
    if spec.category in ROUND:
        return 0.5 * dx
    return 0.5 * math.hypot(dx, dy)


def inner_radius(spec: ObjectSpec, z: float) -> float:
    """m: a container's inner wall radius at height z (m, in its body frame, whose origin is at
    half its height), from its collision shell (sim.objects.VESSELS); clamped to floor and rim."""
    bottom, wall, base = VESSELS[spec.category]
    r, h = 0.5 * spec.dims[0], spec.dims[2]
    floor = -0.5 * h + base
    t = min(1.0, max(0.0, (z - floor) / (0.5 * h - floor)))
    return bottom * r + (r - bottom * r) * t - wall


def refusal(
    held: ObjectSpec, target: ObjectSpec, inside: Sequence[ObjectSpec] = (),
    holds: str = "already holds",
) -> str | None:  # fmt: skip
    """Why `held` cannot be put on or in `target` (said before the arm moves), or None: at all
    (its kind, its size), or, when the target holds `inside` already, for want of room
    (`no_room`; `holds` words it: "the blue bowl already holds the red can: ...")."""
    relation = place_relation(target.category)
    if relation is None:
        return f"a {target.category} cannot hold anything"
    if relation == IN:
        if outline_radius(held) > _opening(target):
            return f"{name(held)} is too big to go in {name(target)}"
    elif min(target.dims[:2]) < SUPPORT_SHARE * min(held.dims[:2]):
        return (
            f"{name(held)} is too wide to stand on {name(target)} "
            f"({100 * min(held.dims[:2]):.0f} cm on {100 * min(target.dims[:2]):.0f} cm)"
        )
    return no_room(held, target, inside, holds) if inside else None


def _opening(target: ObjectSpec) -> float:
    """m: the radius a container's contents must keep inside, halfway up its wall."""
    return inner_radius(target, 0.5 * target.dims[2]) - FIT_MARGIN


def stands_tall(spec: ObjectSpec) -> bool:
    """Whether the object stands on its base and is taller than wide (a cup, a mug, a bottle, a
    can): it stays only where its base rests on a floor."""
    return spec.category in STANDING and spec.dims[2] > min(spec.dims[:2])


def base_radius(spec: ObjectSpec) -> float:
    """m: the radius of the circle the object stands on (a cup's base is narrower than its rim)."""
    r = 0.5 * min(spec.dims[:2])
    return VESSELS[spec.category][0] * r if spec.category in VESSELS else r


def no_room(
    held: ObjectSpec, target: ObjectSpec, inside: Sequence[ObjectSpec],
    holds: str = "already holds",
) -> str | None:  # fmt: skip
    """Why a target that holds `inside` has no room for `held` too, or None. Into a container,
    anything but a ball (which settles on what is there: three balls in a bowl held) must fit
    beside what it holds, their outlines side by side across its opening halfway up (the rule for
    one object alone, `refusal`), and a second object that stands tall (`stands_tall`) must find
    room for its base beside the others' on the floor (bowls taper to half their width: no second
    bottle, can, cup or mug stood in one, 0 of 12 on seeds 0-39); onto a flat top, the footprints
    (`sim.objects.footprint`) of everything on it must together fit within its area."""
    names = " and ".join(name(s) for s in inside)
    them = "it" if len(inside) == 1 else "them"
    relation = place_relation(target.category)
    if relation == IN:
        row = sum(outline_radius(s) for s in (*inside, held))
        if held.category != "ball" and row > _opening(target):
            return f"{name(target)} {holds} {names}: {name(held)} would not fit beside {them}"
        tall = [s for s in inside if stands_tall(s)]
        floor = inner_radius(target, -0.5 * target.dims[2])
        if tall and stands_tall(held) and sum(map(base_radius, (*tall, held))) > floor:
            return (
                f"{name(target)} {holds} {names}: {name(held)} would not stand beside {them} "
                f"on the floor of {name(target)}"
            )
        return None
    dx, dy, _ = target.dims
    area = math.pi * (0.5 * dx) ** 2 if target.category in ROUND else dx * dy
    if sum(math.pi * footprint(s)[2] ** 2 for s in (*inside, held)) > area:
        return f"{name(target)} {holds} {names}: there is no room left on it for {name(held)}"
    return None


def refusal_now(world: World, held_id: int, target_id: int) -> str | None:
    """`refusal` of object `held_id` on object `target_id` with what the target holds now
    (`contents`, the held one left out)."""
    inside = [world.spec(i) for i in contents(world, target_id, held_id)]
    return refusal(world.spec(held_id), world.spec(target_id), inside)


def set_refusal(
    members: Sequence[ObjectSpec], target: ObjectSpec, inside: Sequence[ObjectSpec] = ()
) -> str | None:
    """Why `target` cannot take every one of `members`, put in or on it one after another in
    this order (as `Robot.place` would be asked for each, `refusal` with the earlier ones and
    `inside`, what it holds already, counted in), or None when it can take them all."""
    for k, member in enumerate(members):
        held = (*inside, *members[:k])
        why = refusal(member, target, held, "would already hold" if k else "already holds")
        if why is not None:
            return why
    return None


def lowest_point(spec: ObjectSpec, pose: Pose) -> float:
    """World height (m) of the object's lowest point in this pose, from its dims: a ball's
    sphere, a round object's two end circles (a cup's and a bowl's base narrower than its rim),
    a box's corners. (pybullet's AABB of a tilted compound reaches well below it.)"""
    dx, dy, dz = spec.dims
    z = float(pose.position[2])
    if spec.category == "ball":
        return z - 0.5 * dx
    R = np.array(p.getMatrixFromQuaternion(pose.orientation.tolist())).reshape(3, 3)
    if spec.category in ROUND:
        up_z = float(R[2, 2])
        across = math.sqrt(max(0.0, 1.0 - up_z * up_z))  # how far a circle of radius 1 dips
        r = 0.5 * dx
        base = VESSELS[spec.category][0] * r if spec.category in VESSELS else r
        return z + min(
            -0.5 * dz * up_z - base * across,
            0.5 * dz * up_z - r * across,
        )
    corners = np.array([[sx * dx, sy * dy, sz * dz] for sx in (-0.5, 0.5)
                        for sy in (-0.5, 0.5) for sz in (-0.5, 0.5)])  # fmt: skip
    return z + float((corners @ R.T)[:, 2].min())


def poses(world: World) -> dict[int, Pose]:
    """Every object's pose now, by scene id (take it before a place, for `check_support`)."""
    out = {}
    for i in world.bodies:
        pos, orn = world.object_pose(i)
        out[i] = Pose(pos, orn)
    return out


def _up(orientation: np.ndarray) -> np.ndarray:
    return np.array(p.getMatrixFromQuaternion(orientation.tolist())).reshape(3, 3)[:, 2]


def tilt_between(a: np.ndarray, b: np.ndarray) -> float:
    """rad between the up axes of two orientations (quaternions x y z w)."""
    return math.acos(float(np.clip(np.dot(_up(a), _up(b)), -1.0, 1.0)))


def leans(orientation: np.ndarray) -> float:
    """rad between the up axis of an orientation (quaternion x y z w) and the vertical."""
    return tilt_between(np.array([0.0, 0.0, 0.0, 1.0]), orientation)


def _local(point: np.ndarray, pose: Pose) -> np.ndarray:
    """A world point in the frame of a pose."""
    inv_pos, inv_orn = p.invertTransform(pose.position.tolist(), pose.orientation.tolist())
    local, _ = p.multiplyTransforms(inv_pos, inv_orn, point.tolist(), (0.0, 0.0, 0.0, 1.0))
    return np.array(local)


def _upward_forces(world: World, body: int, steps: int) -> dict[int, float]:
    """Mean upward force (N) each other body's contacts put on `body` over `steps` steps (the
    world is stepped; the normal force along the contact normal's vertical component)."""
    total: dict[int, float] = {}
    for _ in range(steps):
        p.stepSimulation(physicsClientId=world.client)
        for pt in p.getContactPoints(bodyA=body, physicsClientId=world.client):
            # Each point: (flag, bodyA, bodyB, linkA, linkB, posOnA, posOnB, normalOnB, distance,
            # normalForce, ...); normalOnB points from B towards A (pybullet quickstart guide).
            other, sign = (pt[2], 1.0) if pt[1] == body else (pt[1], -1.0)
            total[other] = total.get(other, 0.0) + sign * pt[9] * pt[7][2]
    return {b: f / steps for b, f in total.items()}


def _shares(world: World, body: int, steps: int) -> tuple[dict[int, float], float]:
    """The share of the body's weight each other body carries (only those pushing up), and the
    share carried in all."""
    mass = p.getDynamicsInfo(body, -1, physicsClientId=world.client)[0]
    weight = mass * 9.81
    forces = _upward_forces(world, body, steps)
    shares = {b: f / weight for b, f in forces.items() if f > 0}
    return shares, sum(shares.values())


def _label(world: World, body: int) -> str:
    if body == world.table_body:
        return "table"
    if body == world.robot_body:
        return "the arm"
    return next((str(i) for i, b in world.bodies.items() if b == body), f"body {body}")


def _spec(world: World, object_id: int) -> ObjectSpec:
    return next(s for s in world.specs if s.id == object_id)


def _target_moved(world: World, target: ObjectSpec, before: Pose) -> str | None:
    pos, orn = world.object_pose(target.id)
    tipped = tilt_between(before.orientation, orn)
    if tipped >= OVER:
        return f"it knocked {name(target)} over"
    if tipped >= MAX_TILT:
        return f"it tipped {name(target)} by {math.degrees(tipped):.0f} degrees"
    shift = float(np.linalg.norm(pos - before.position))
    if shift >= MAX_SHIFT:
        return f"it pushed {name(target)} {shift * 100:.0f} cm"
    return None


def _carriers(
    world: World, held: int, target: ObjectSpec, steps: int
) -> tuple[dict[int, float], float, float]:
    """(shares by body, share carried in all, share carried by the target and by objects that
    rest on it)."""
    shares, carried = _shares(world, world.bodies[held], steps)
    target_body = world.bodies[target.id]
    on_target = shares.get(target_body, 0.0)
    for i, b in world.bodies.items():
        if b in shares and i not in (held, target.id) and _rests_on(world, b, target_body):
            on_target += shares[b]
    return shares, carried, on_target


def _rests_on(world: World, body: int, target_body: int) -> bool:
    """Whether the body's main carrier, or its main carrier's, and so on for STACK_DEPTH bodies,
    is the target (a block on a block in a bowl rests in the bowl)."""
    for _ in range(STACK_DEPTH):
        below, _ = _shares(world, body, 1)
        if not below:
            return False
        body = max(below, key=lambda k: below[k])
        if body == target_body:
            return True
        if world.object_of(body) is None:  # the table, the floor, the arm
            return False
    return False


def _carried_wrong(
    world: World, held_spec: ObjectSpec, target: ObjectSpec, shares: dict[int, float],
    carried: float, on_target: float, still: bool,
) -> str | None:  # fmt: skip
    """Why the contacts do not say the target carries the object, or None. still: the object
    did not move while the forces were measured (then friction carries what the normal forces
    do not: a ball wedged in a cup's tapering wall is held two thirds by friction)."""
    arm = shares.get(world.robot_body, 0.0) if world.robot_body is not None else 0.0
    if arm > CARRY_SHARE:
        return "it is still caught in the gripper"
    if carried < MIN_CARRIED and not still:
        return "it is still moving"
    table = shares.get(world.table_body, 0.0)
    if table > CARRY_SHARE:
        if on_target < CARRY_SHARE:
            return "it fell onto the table"
        return f"it leans on {name(target)} but stands partly on the table"
    if on_target >= TARGET_SHARE * carried:
        return None
    if shares.get(world.floor_body, 0.0) > CARRY_SHARE:
        return "it fell off the table"
    # What else carries it: other objects (not the table, the arm, the floor or the target).
    others = {
        b: s for b, s in shares.items() if world.object_of(b) not in (None, target.id)
    }  # fmt: skip
    if others:
        body = max(others, key=lambda k: others[k])
        other = _spec(world, int(_label(world, body)))
        if on_target < CARRY_SHARE:
            return f"it ended on {name(other)}, not on {name(target)}"
        return f"it leans on {name(other)}"
    return f"it is not resting on {name(target)}"


def _over(target: ObjectSpec, centre: np.ndarray, margin: float = 0.0) -> bool:
    """Whether a point in the target's frame lies over its footprint (its dims: a round object's
    circle, a box's rectangle), `margin` m inside its edge."""
    dx, dy, _ = target.dims
    if target.category in ROUND:
        return math.hypot(centre[0], centre[1]) <= 0.5 * dx - margin
    return abs(centre[0]) <= 0.5 * dx - margin and abs(centre[1]) <= 0.5 * dy - margin


def on_table(world: World, object_id: int) -> bool:
    """Whether the object touches the table (within TABLE_TOUCH): it stands there, and does not
    only lie in or on another object."""
    near = p.getClosestPoints(
        world.bodies[object_id], world.table_body, TABLE_TOUCH, physicsClientId=world.client
    )
    return bool(near)


def _lies_in(world: World, object_id: int, target_id: int) -> bool:
    """Whether the object's centre is over the target's footprint and above its bottom."""
    pos, orn = world.object_pose(target_id)
    target = _spec(world, target_id)
    centre = _local(np.asarray(world.object_position(object_id)), Pose(pos, orn))
    return bool(centre[2] > -0.5 * target.dims[2] and _over(target, centre))


def contents(world: World, target_id: int, *exclude: int) -> list[int]:
    """Scene ids of the objects (but the excluded ones: the held one) lying in or on the target
    now: off the table, their centre over the target's footprint and above its bottom."""
    return [
        i
        for i in world.bodies
        if i != target_id
        and i not in exclude
        and not on_table(world, i)
        and not world.off_table(i)
        and _lies_in(world, i, target_id)
    ]


def supports(world: World, object_id: int) -> list[int]:
    """Scene ids of the objects the object lies in or on (those whose `contents` it is)."""
    if on_table(world, object_id) or world.off_table(object_id):
        return []
    return [j for j in world.bodies if j != object_id and _lies_in(world, object_id, j)]


def _misplaced(
    world: World, held: ObjectSpec, target: ObjectSpec, relation: str, margin: float = 0.0
) -> str | None:
    """Why the object's pose is not on/in the target's footprint (its centre `margin` m inside a
    flat top's edge), or None."""
    t_pos, t_orn = world.object_pose(target.id)
    t_pose = Pose(t_pos, t_orn)
    pos, orn = world.object_pose(held.id)
    centre = _local(pos, t_pose)
    # The held object's lowest point above the target's centre (the target stands upright:
    # _target_moved has passed).
    bottom = lowest_point(held, Pose(pos, orn)) - float(t_pos[2])
    dx, dy, dz = target.dims
    if relation == ON:
        inside = _over(target, centre, margin)
        top = PLATE_TOP * dz if target.category == "plate" else 0.5 * dz
        if bottom < top - TOP_TOLERANCE:
            return f"it is beside {name(target)}, not on it"
        if not inside:
            return f"it hangs over the edge of {name(target)}"
        return None
    _, _, base = VESSELS[target.category]
    floor, rim = -0.5 * dz + base, 0.5 * dz
    if bottom >= rim - RIM_TOLERANCE or outline_radius(held) > inner_radius(target, rim):
        return f"it is resting on the rim of {name(target)}"
    if bottom < floor - TOP_TOLERANCE:
        return f"it is beside {name(target)}, not in it"
    z = min(max(float(centre[2]), floor), rim)
    if math.hypot(centre[0], centre[1]) > inner_radius(target, z):
        return f"it is caught on the rim of {name(target)}"
    return None


def check_support(
    world: World,
    held_id: int,
    target_id: int,
    before: Mapping[int, Pose],
    steps: int = FORCE_STEPS,
    margin: float = 0.0,
) -> Support:
    """Whether object `held_id` rests on/in object `target_id` (see the module docstring);
    before: the poses from `poses(world)` taken before the place. Steps the world `steps` times
    to average the contact forces. margin: m the centre must be inside a flat top's edge
    (`keeps`)."""
    held, target = _spec(world, held_id), _spec(world, target_id)
    relation = place_relation(target.category)
    start, _ = world.object_pose(held_id)
    shares, carried, on_target = _carriers(world, held_id, target, steps)
    end, _ = world.object_pose(held_id)
    still = float(np.linalg.norm(end - start)) < REST_DRIFT
    carried_by = {_label(world, b): round(s, 3) for b, s in shares.items()}
    why = refusal(held, target) if relation is None else None
    why = why or _target_moved(world, target, before[target_id])
    why = why or _carried_wrong(world, held, target, shares, carried, on_target, still)
    if why is None and relation is not None:
        why = _misplaced(world, held, target, relation, margin)
    if why is None and held.category in STANDING:
        _, orn = world.object_pose(held_id)
        if leans(orn) > stands_within(relation):
            why = f"it fell over {'in' if relation == IN else 'on'} {name(target)}"
    return Support(why is None, why, relation, carried_by)


def stands_within(relation: str | None) -> float:
    """rad a standing object put in (STANDS_IN) or on (STANDS_ON) its support may lean."""
    return STANDS_IN if relation == IN else STANDS_ON


def fell_over(world: World, object_id: int, before: Pose, relation: str | None) -> bool:
    """Whether an object that stands (`STANDING`) and stood upright in pose `before` leans now by
    more than an object put on (STANDS_ON) or in (STANDS_IN) its support may: it fell over."""
    if world.spec(object_id).category not in STANDING:
        return False
    limit = stands_within(relation)
    return leans(before.orientation) <= limit < leans(world.object_pose(object_id)[1])


def keeps(world: World, held_id: int, target_id: int, before: Mapping[int, Pose]) -> Support:
    """The robot's own verdict on a place, stricter than `check_support` so that the same check
    run later (the bench's, 10 s on) still passes: `check_support` with the centre KEEP_MARGIN
    inside a flat top's edge, now and again after KEEP_WAIT s (a mug whose centre stood at a
    can's edge passed, failed and passed again as it crept 1 mm), and the arm pressing on it with
    less than ARM_PRESS of its weight in any direction (a hand with no free way home left its
    fingers on a can with 60 % of its weight: they pressed it sideways, which the support check's
    upward shares do not count, and 10 s on the box carried it no more)."""
    verdict = check_support(world, held_id, target_id, before, margin=KEEP_MARGIN)
    if verdict.ok and world.robot_body is not None:
        body = world.bodies[held_id]
        pressed = sum(
            pt[9] for pt in p.getContactPoints(world.robot_body, body, physicsClientId=world.client)
        )
        weight = p.getDynamicsInfo(body, -1, physicsClientId=world.client)[0] * 9.81
        if pressed > ARM_PRESS * weight:
            return Support(False, "it is still caught in the gripper", verdict.relation, {})
    if not verdict.ok:
        return verdict
    for _ in range(int(KEEP_WAIT / p.getPhysicsEngineParameters(world.client)["fixedTimeStep"])):
        p.stepSimulation(physicsClientId=world.client)
    return check_support(world, held_id, target_id, before, margin=KEEP_MARGIN)


def check_on_table(
    world: World, held_id: int, spot: np.ndarray, steps: int = FORCE_STEPS
) -> Support:
    """Whether object `held_id` stands on the table at `spot` (x, y metres), as a put down must
    leave it: the table carries its weight (not the arm, not another object), it stands upright
    as it stood in the scene (a ball any way up), and its centre is within PUT_DOWN_TOLERANCE of
    the spot. Steps the world `steps` times to average the contact forces."""
    held = _spec(world, held_id)
    start, _ = world.object_pose(held_id)
    shares, carried = _shares(world, world.bodies[held_id], steps)
    end, orn = world.object_pose(held_id)
    still = float(np.linalg.norm(end - start)) < REST_DRIFT
    carried_by = {_label(world, b): round(s, 3) for b, s in shares.items()}
    arm = shares.get(world.robot_body, 0.0) if world.robot_body is not None else 0.0
    table = shares.get(world.table_body, 0.0)
    others = {i: s for b, s in shares.items() if (i := world.object_of(b)) is not None}
    why = None
    if arm > CARRY_SHARE:
        why = "it is still caught in the gripper"
    elif carried < MIN_CARRIED and not still:
        why = "it is still moving"
    elif table < TARGET_SHARE * carried and others:
        other = name(_spec(world, max(others, key=lambda k: others[k])))
        why = f"it leans on {other}"
        if table < CARRY_SHARE:
            why = f"it ended on {other}, not on the table"
    elif table < TARGET_SHARE * carried:
        why = "it is not resting on the table"
    elif held.category != "ball" and leans(orn) > STANDS_ON:
        why = "it fell over on the table"
    else:
        off = float(np.linalg.norm(end[:2] - np.asarray(spot, float)[:2]))
        if off > PUT_DOWN_TOLERANCE:
            moved = "rolled" if held.category == "ball" else "slid"
            why = f"it {moved} {off * 100:.0f} cm from where it was put down"
    return Support(why is None, why, ON, carried_by)
