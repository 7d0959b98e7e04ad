"""Putting the held object down on the table ("put it back"): where, and the hover poses there.

`free_spots` says where on the table the object may go: the point asked for, or the nearest
points around it where its footprint keeps PUT_DOWN_MARGIN from every other object's and its
centre is within the arm's reach (`sim.layout.in_workspace`, where scenes place objects);
`table_hovers` plans the hover poses over them as a place does over a target (`sim.place`), the
table's top (z = 0) being the top. `sim.skills.Robot.put_down` rehearses them and
`sim.support.check_on_table` judges the outcome. Positions are world metres.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import replace

import numpy as np
import pybullet as p

from sim import layout
from sim.mico import Kinematics
from sim.motion import Arm, Attached
from sim.objects import ObjectSpec, footprint
from sim.place import HOVER_GAP, PAST_TOP, PLACE_LEANS, Hover, hovers_over
from sim.transit import NoWay, Transit
from sim.world import World

# m kept between the put-down object's footprint and any other's (scenes of 8 objects leave 25 mm
# where there is room, `sim.scene.GAPS`: in seeds 0-79 every object's own spot had >= 10 mm).
PUT_DOWN_MARGIN = 0.005
SEARCH_STEP = 0.01  # m between the rings of points searched around the point asked for
SEARCH_RADIUS = 0.25  # m: the farthest from the point asked for that a free spot is looked for
SPOT_SPACING = 0.02  # m at least between two spots tried (nearer ones plan the same)
SPOTS_TRIED = 6  # free spots offered to the rehearsals, nearest first
# Ways found blocked after which a put down gives up (from the carry pose; the dialogue's robot
# tries once more from home): fewer than a place's, the table being flat and open.
PUT_DOWN_BLOCKED = 12
UPRIGHT_TILT = math.radians(30)  # an object tilted further than this lies on its side
NO_ROOM = "there is no free spot on the table near there"


def footprints(world: World, *exclude: int) -> list[tuple[np.ndarray, float]]:
    """Each object's footprint on the table now (but the excluded ids'): (centre (x, y), radius)
    m. An upright object's is the circle scenes are laid out by (`sim.objects.footprint`, a
    mug's reaching out towards its handle); a tilted one's, the circle round its world box."""
    out = []
    for i in world.bodies:
        if i in exclude or world.off_table(i):
            continue
        pos, orn = world.object_pose(i)
        if p.getMatrixFromQuaternion(orn.tolist())[8] >= math.cos(UPRIGHT_TILT):
            yaw = p.getEulerFromQuaternion(orn.tolist())[2]
            here = replace(world.spec(i), x=float(pos[0]), y=float(pos[1]), yaw=yaw)
            cx, cy, radius = footprint(here)
            out.append((np.array([cx, cy]), radius))
        else:
            lo, hi = world.aabb(i)
            out.append((0.5 * (lo[:2] + hi[:2]), 0.5 * float(np.linalg.norm(hi[:2] - lo[:2]))))
    return out


def free_spots(
    world: World, held: ObjectSpec, xy: Sequence[float] | np.ndarray
) -> list[np.ndarray]:
    """Points (x, y) where the held object may be put down, nearest the point asked for first:
    that point and rings around it every SEARCH_STEP out to SEARCH_RADIUS, each within reach,
    with the object's footprint PUT_DOWN_MARGIN clear of every other object's; at most SPOTS_TRIED,
    SPOT_SPACING apart. Empty when the table is full there."""
    asked = np.asarray(xy, float)[:2]
    others = footprints(world, held.id)
    _, _, radius = footprint(held)  # about its centre: which way a mug's handle ends is not known
    found: list[np.ndarray] = []
    for ring in range(int(round(SEARCH_RADIUS / SEARCH_STEP)) + 1):
        r = ring * SEARCH_STEP
        count = 1 if ring == 0 else max(8, int(2 * math.pi * r / SEARCH_STEP))
        for k in range(count):
            angle = 2 * math.pi * k / count
            spot = asked + r * np.array([math.cos(angle), math.sin(angle)])
            if not layout.in_workspace(float(spot[0]), float(spot[1])):
                continue
            if any(float(np.linalg.norm(spot - c)) < radius + rc + PUT_DOWN_MARGIN
                   for c, rc in others):  # fmt: skip
                continue
            if any(float(np.linalg.norm(spot - f)) < SPOT_SPACING for f in found):
                continue
            found.append(spot)
            if len(found) >= SPOTS_TRIED:
                return found
    return found


def table_hovers(
    world: World, arm: Arm, kin: Kinematics, transit: Transit, held: ObjectSpec, offset: Attached,
    spots: list[np.ndarray], max_blocked: int,
) -> Iterator[Hover | NoWay]:  # fmt: skip
    """Hover poses with the held object over the spots, just above the table, best first (as
    `sim.place.hovers_over`, both uprights of each turn in turn: stood up again or as held, a
    way for one of them is often there when all turns of the other have none); the descent may
    go HOVER_GAP + PAST_TOP down, the table stops it."""
    return hovers_over(
        world, arm, kin, transit, held, offset, spots, 0.0, HOVER_GAP + PAST_TOP, PLACE_LEANS,
        max_blocked, uprights_first=False,
    )  # fmt: skip
