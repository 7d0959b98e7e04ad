"""Planning one grasp of a pick: the way to the pre-grasp, the straight approach, the lift and the
carry, each checked by IK and collision tests before anything moves (`sim.skills.Robot.pick`
then rehearses it). Positions are world metres, quaternions x y z w.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pybullet as p

from sim.grasps import RIM_WALL, TOP_DOWN, Grasp
from sim.mico import HOME, Kinematics, finger_for_width
from sim.motion import Arm, Attached
from sim.support import IN, place_relation, supports
from sim.transit import NoWay, Transit
from sim.world import World

TARGET_CLEARANCE = 0.001  # m the open fingers keep from the object on their way in
TABLE_CLEARANCE = 0.001  # m the arm keeps from the table's top on the way in to a grasp
PUSHES = "the open fingers would push it"
LOW_LIFT = 0.01  # m a lift that cannot go all the way rises at least above what counts as lifted
# The fingers closed on a bowl's wall at its rim (rad, proximal and distal; `PickPlan.late`).
RIM_CLOSED = (finger_for_width(RIM_WALL)[0], 0.0)
SAME_BRANCH = 0.05  # rad: an arm this near HOME everywhere solves from HOME already


@dataclass
class PickPlan:
    """The joint paths of a pick: to the grasp (via the pre-grasp), lift, carry (None: stay);
    low: the lift ends lower than a pick's usually does, where the arm ran out of reach; late:
    a pinch of a bowl's rim whose fingers, closed on its wall, touch the wider bowl it stands in
    (such a pinch often closes on both walls and lifts neither, spent seeds 2681 and 2694, but
    may hold where no other does, seed 2775). Both are rehearsed after every other grasp."""

    approach: np.ndarray
    lift: np.ndarray
    carry: np.ndarray | None
    low: bool = False
    late: bool = False


@dataclass(frozen=True)
class Reach:
    """The pick's distances (m): backed off along the approach before the final move, lifted
    straight up after grasping, and the least rise that still counts as lifted."""

    approach_distance: float
    lift_height: float
    min_lift: float


def attachment(world: World, object_id: int, ee_pos: np.ndarray, ee_orn: np.ndarray) -> Attached:
    """The object's pose in the end-effector frame if the EE were at (ee_pos, ee_orn)."""
    pos, orn = world.object_pose(object_id)
    inv_pos, inv_orn = p.invertTransform(ee_pos.tolist(), ee_orn.tolist())
    rel_pos, rel_orn = p.multiplyTransforms(inv_pos, inv_orn, pos.tolist(), orn.tolist())
    return Attached(world.bodies[object_id], np.array(rel_pos), np.array(rel_orn))


def _vessels(world: World, ids: list[int]) -> list[int]:
    """The bodies of those objects that hold what is in them (bowls, cups, mugs)."""
    return [world.bodies[i] for i in ids if place_relation(world.spec(i).category) == IN]


def plan_pick(
    world: World, arm: Arm, kin: Kinematics, transit: Transit, reach: Reach, object_id: int,
    grasp: Grasp,
) -> PickPlan | NoWay:  # fmt: skip
    """Joint paths for one grasp, or why not (IK, or which object is in the way). The arm takes
    the grasp in the IK branch nearest where it is and, where that one has no plan, in the one
    nearest HOME: from wherever the arm starts (pointing at the object, say) a pick then has
    every plan it has from HOME (a forearm folded the other way was in the way of a bowl)."""
    plan = _plan_pick(world, arm, kin, transit, reach, object_id, grasp, arm.q())
    if isinstance(plan, NoWay) and float(np.abs(arm.q() - HOME).max()) > SAME_BRANCH:
        from_home = _plan_pick(world, arm, kin, transit, reach, object_id, grasp, HOME)
        if not isinstance(from_home, NoWay):
            return from_home
    return plan


def _plan_pick(
    world: World, arm: Arm, kin: Kinematics, transit: Transit, reach: Reach, object_id: int,
    grasp: Grasp, seed: np.ndarray,
) -> PickPlan | NoWay:  # fmt: skip
    """`plan_pick` with the grasp's IK solved from `seed` (joint angles, rad)."""
    q_now = arm.q()
    q_grasp = kin.ik(grasp.position, grasp.orientation, seed=seed, random_seeds=6)
    if q_grasp is None:
        return NoWay("out of reach")
    # The pre-grasp backs off along the approach; nearer where the arm cannot reach as far.
    for back in (1.0, 0.6, 0.35):
        pre = grasp.position - back * reach.approach_distance * grasp.approach
        q_pre = kin.ik(pre, grasp.orientation, seed=q_grasp, random_seeds=0)
        if q_pre is not None:
            break
    if q_pre is None:
        return NoWay("out of reach from behind")
    # Planned backwards from the grasp, so the arm arrives in the grasp's IK branch.
    reverse = arm.line(q_grasp, grasp.position, pre, grasp.orientation)
    if reverse is None:
        return NoWay("no straight approach")
    approach = reverse[::-1]
    q_pre = approach[0]
    open_hand = (grasp.preshape, 0.0)
    # From above, the fingers may brush what the object stands in (a bowl's wall): the rehearsal
    # judges whether that moved it. From the front, its wall is in the way. The table's top is
    # flat and where the plan has it: the fingers keep TABLE_CLEARANCE from it, not the arm's
    # clearance kept from objects (a rim grasp of a 4.3 cm bowl passes a finger tip 2-4 mm over
    # it: dev seed 24 of 10 objects).
    below = supports(world, object_id) if grasp.kind == TOP_DOWN else []
    around = world.obstacles(object_id, *below)
    nearby = [body for body in around if body != world.table_body]
    hit = arm.first_collision(approach, nearby, fingers=open_hand)
    if hit is None and world.table_body in around:
        hit = arm.first_collision(approach, [world.table_body], None, TABLE_CLEARANCE, open_hand)
    if hit is not None:
        return NoWay(f"the approach is blocked by {world.name_of(hit)}", hit)
    target = [world.bodies[object_id]]
    if arm.first_collision(approach, target, None, TARGET_CLEARANCE, open_hand) is not None:
        return NoWay(PUSHES)
    # Closed on the wall, a rim pinch's fingers touching what the bowl stands in (`PickPlan.late`)
    vessels = _vessels(world, below) if grasp.rim else []
    late = bool(vessels) and (
        arm.first_collision(approach[-1:], vessels, None, 0.0, RIM_CLOSED) is not None
    )
    # Straight up by lift_height, or less where the arm runs out of reach (still > min_lift);
    # failing both, as high as it gets holding the hand so, at least LOW_LIFT above min_lift
    # (`PickPlan.low`): far out, a level hand over a can lifts 6 cm and not 8 (dev seed 134,
    # where the leaning grips that lift higher slipped).
    orn = grasp.orientation
    low = False
    for rise in (reach.lift_height, 0.5 * (reach.lift_height + reach.min_lift) + 0.01):
        lifted = grasp.position + np.array([0.0, 0.0, rise])
        lift = arm.line(approach[-1], grasp.position, lifted, orn)
        if lift is not None:
            break
    if lift is None:
        top = (grasp.position + np.array([0.0, 0.0, reach.lift_height]), orn)
        lift = arm.glide(approach[-1], (grasp.position, orn), top, as_far_as_it_goes=True)
        low = True
        risen = None if lift is None else float(kin.fk(lift[-1])[0][2] - grasp.position[2])
        if risen is None or risen < reach.min_lift + LOW_LIFT:
            return NoWay("cannot lift it from there")
    assert lift is not None
    held = attachment(world, object_id, grasp.position, grasp.orientation)
    # Straight up out of what it stands in or on (a bowl's walls widen upwards), as off the table.
    others = world.obstacles(object_id, *supports(world, object_id))
    others.remove(world.table_body)
    hit = arm.first_collision(lift, others, held, fingers=open_hand)
    if hit is not None:
        return NoWay(f"lifting is blocked by {world.name_of(hit)}", hit)
    to_pre = transit.to(q_now, pre, grasp.orientation, q_pre, world.obstacles(), None, open_hand)
    if isinstance(to_pre, NoWay):
        return to_pre
    carry = transit.carry(lift[-1], grasp.orientation, held, object_id, open_hand)
    return PickPlan(np.vstack([to_pre, approach[1:]]), lift, carry, low, late)
