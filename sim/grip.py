"""How a picked object sits in the fingers: the flaws for which a pick's rehearsal tries another
grasp first (`sim.skills.Robot.pick`; when every grasp has one, the first that held is used).

- Askew: the object hangs more than HANGS_ASKEW from upright (it was shaken loose on the way, and
  a place sets it down tilted).
- High on a ball: the fingers hold a ball where their contacts lie, weighted by force, more than
  BALL_HIGH of its radius above its centre. Squeezed above its middle, a ball slides in the
  fingers while the arm moves (seed 18: a ball taken out of a bowl 1.2 cm above its centre fell
  out on the way in every rehearsal of putting it back; taken 0.6 cm above, it stayed).
"""

from __future__ import annotations

import math

import pybullet as p

from sim.world import World

# rad from upright beyond which a held object hangs askew (a mug held 58 degrees askew fell on
# the way, 36).
HANGS_ASKEW = math.radians(45)
BALL_HIGH = 0.25  # share of a ball's radius its grip may lie above its centre


def hold_flaw(world: World, arm_body: int, held: int) -> str | None:
    """What is wrong with how object `held` sits in the fingers of the arm (pybullet body
    `arm_body`), said as a reason, or None."""
    _, orn = world.object_pose(held)
    tilt = math.acos(min(1.0, abs(p.getMatrixFromQuaternion(orn.tolist())[8])))
    if tilt > HANGS_ASKEW:
        return "it hangs askew in the gripper"
    spec = world.spec(held)
    if spec.category != "ball":
        return None
    pos, _ = world.object_pose(held)
    points = p.getContactPoints(arm_body, world.bodies[held], physicsClientId=world.client)
    force = sum(pt[9] for pt in points)
    if force <= 0.0:
        return None
    above = sum(pt[9] * (pt[6][2] - pos[2]) for pt in points) / force
    return "it is held above its middle" if above > BALL_HIGH * 0.5 * spec.dims[0] else None
