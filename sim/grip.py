"""How a picked object sits in the fingers: the flaws for which a pick's rehearsal tries another
grasp first (`sim.skills.Robot.pick`; when every grasp has one, the first that held is used).

- Askew: the object hangs more than HANGS_ASKEW from upright, TALL_ASKEW if it stands taller than
  wide (it was shaken loose on the way, and a place sets it down tilted). Not a ball: it has no
  upright (bench --beyond seed 18's ball, rolled over in the bowl it was put in, was askew in
  every grasp that took it out).
- High on a ball: the fingers hold a ball where their contacts lie, weighted by force, more than
  BALL_HIGH of its radius above its centre. Squeezed above its middle, a ball slides in the
  fingers while the arm moves (seed 18: a ball taken out of a bowl 1.2 cm above its centre fell
  out on the way in every rehearsal of putting it back; taken 0.6 cm above, it stayed).
- By its top edge: a finger of a flat-topped object (block, box, can) touches it nowhere more
  than EDGE_ONLY below its top, so the tip presses on the edge alone and the object pivots out
  of the fingers while the arm moves (bench --beyond seed 55: a 4.5 cm block so held fell on the
  way to the plate in every rehearsal; held as usual, each finger also touches its side 3 cm
  below the top).
"""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from sim.mico import Kinematics
from sim.motion import Arm, Attached
from sim.support import name, stands_tall
from sim.world import World

# rad from upright beyond which a held object hangs askew (a mug held 58 degrees askew fell on
# the way, seed 36); TALL_ASKEW for one standing taller than wide (`sim.support.stands_tall`),
# whose base set down so tilted lands on its edge and tips it over (spent seed 2642: a bottle
# taken off a plate 30 degrees askew fell over in every put down; held by the grasp rehearsed
# next, it hung straighter and stood). A bowl held by its rim hangs 30 degrees over and is stood
# up on the way down (`sim.release._stand_up`).
HANGS_ASKEW = math.radians(45)
TALL_ASKEW = math.radians(20)
BALL_HIGH = 0.25  # share of a ball's radius its grip may lie above its centre
EDGE_ONLY = 0.004  # m below a flat top within which all of a finger's contacts hold it by the edge
FLAT_TOPPED = frozenset({"block", "box", "can"})
ROLL_STEPS = 24  # wrist rolls tried over a full turn
ROLL_GAIN = math.radians(15)  # the least a turn of the wrist at HOME must stand the object up


def hold_flaw(world: World, arm: Arm, held: int) -> str | None:
    """What is wrong with how object `held` sits in the fingers of the arm, said as a reason, or
    None."""
    pos, orn = world.object_pose(held)
    R = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
    spec = world.spec(held)
    most = TALL_ASKEW if stands_tall(spec) else HANGS_ASKEW
    if spec.category != "ball" and math.acos(min(1.0, abs(R[2, 2]))) > most:
        return "it hangs askew in the gripper"
    if spec.category not in FLAT_TOPPED and spec.category != "ball":
        return None
    points = p.getContactPoints(arm.body, world.bodies[held], physicsClientId=world.client)
    if spec.category in FLAT_TOPPED:
        top = 0.5 * spec.dims[2]
        return "it is held by its top edge" if _by_edge(arm, points, pos, R, top) else None
    force = sum(pt[9] for pt in points)
    if force <= 0.0:
        return None
    above = sum(pt[9] * (pt[6][2] - pos[2]) for pt in points) / force
    return "it is held above its middle" if above > BALL_HIGH * 0.5 * spec.dims[0] else None


def _by_edge(arm: Arm, points: list, pos: np.ndarray, R: np.ndarray, top: float) -> bool:
    """Whether a finger of the arm touches the object (its contact `points`, its centre `pos`
    and rotation `R`, its top `top` m above its centre) only within EDGE_ONLY of its top."""
    for links in arm.finger_links():
        depths = [top - float((np.array(pt[6]) - pos) @ R[:, 2]) for pt in points if pt[3] in links]
        if depths and max(depths) < EDGE_ONLY:
            return True
    return False


def upright_roll(kin: Kinematics, q: np.ndarray, held: Attached) -> np.ndarray:
    """q with the wrist's last joint (the roll about the approach) turned, within its range, to
    where the held object (its pose in the hand `held`) stands nearest upright: HOME holds the
    hand as it is for any grip, and from the front a can was carried home 133 degrees over."""

    def tilt(roll: float) -> float:
        _, ee_orn = kin.fk(np.r_[q[:5], roll])
        _, orn = p.multiplyTransforms((0, 0, 0), ee_orn, (0, 0, 0), held.orientation)
        return float(p.getMatrixFromQuaternion(orn)[8])

    rolls = q[5] + np.linspace(-math.pi, math.pi, ROLL_STEPS + 1)
    best = max(rolls, key=lambda r: (round(tilt(r), 3), -abs(r - q[5])))
    # Only a turn that stands it up by ROLL_GAIN: a can held from above (65 degrees over at HOME
    # whatever the turn) was turned for under a degree and slipped out on the next pick.
    if math.acos(min(1.0, tilt(best))) > math.acos(min(1.0, tilt(q[5]))) - ROLL_GAIN:
        return np.asarray(q, float).copy()
    return np.r_[q[:5], best]


def slip_reason(
    world: World, held: int, before: dict[int, np.ndarray], risen: float, min_lift: float
) -> str:
    """Why a pick's lift did not bring object `held` along in both fingers, said as a reason:
    it rose `risen` m from where it was (`before`: each object's position before the pick);
    where another object rose more than `min_lift` m with it, that is what the fingers closed
    on (the mug a ball lies in: no finger fits between them)."""
    risen_with = [
        i for i, at in before.items()
        if i != held and world.object_position(i)[2] - at[2] > min_lift
    ]  # fmt: skip
    if risen_with:
        return f"the fingers caught {name(world.spec(risen_with[0]))} and lifted it too"
    return f"it slipped out of the gripper (rose {risen * 100:.1f} cm)"
