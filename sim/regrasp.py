"""Taking the held object again when the grip it is held by does not get it onto the target.

A grasp is chosen when the object is picked, before anyone says where it goes: a bottle whose
forward grasps were blocked where it stood is held from above, and from above the hand cannot
reach down into a bowl half a metre out; a wide cup held from above rocks in the bowl it is let
go into (dev pairs, seeds 80-159: every place miss was of an object held from the top, 8 of 391
such places, none of 145 held from the front; 7 of the 8 cups, mugs and cans). So when no
hover pose over the target can be planned with the grip the object has (every option out of
reach or blocked, nothing rehearsed), or every place rehearsed with it failed while the request
has REGRASP_MIN rehearsals left, `regrasp` sets the object down on the table in front of the
robot, on the target's side (`sim.put_down`'s hover poses; it need only stand upright on the
table, wherever it ends), and picks it again from there, each grasp rehearsed together with the
place, as `Robot.pick_and_place` does; after failed places, not by the grip that failed
(`Grasp.family`). All of it is one rehearsal (`Robot._try`): kept only when the object ends on
or in the target, nothing knocked; otherwise the world is as it was, the object still held,
and the place's own failure is the answer.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import replace
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from sim import layout
from sim.objects import ObjectSpec, footprint
from sim.put_down import PUT_DOWN_MARGIN, footprints
from sim.retake import set_down

if TYPE_CHECKING:
    from sim.grasps import Family
    from sim.skills import Attempt, Robot, SkillResult

# Where it is set down: among points on rings SET_DOWN_RADII m from the robot's base within
# SET_DOWN_SPREAD rad of the target's azimuth (every SET_DOWN_STEP rad), the one with the most room
# around its footprint (up to ENOUGH_ROOM m; nearer the target's azimuth first among equals): the
# near part of the workspace, where a forward grasp's way in is clearest.
SET_DOWN_RADII = (0.30, 0.34, 0.38)
SET_DOWN_SPREAD = 0.6
SET_DOWN_STEP = 0.1
ENOUGH_ROOM = 0.06
REGRASP_PICKS = 3  # grasps rehearsed, each with the places that follow it
REGRASP_PLACES = 3  # place rehearsals after each grasp
REGRASP_MIN = 2  # rehearsals left that a regrasp after failed places needs: a pick, a place
# (its set down is not counted: `sim.rehearsal`)


def set_down_point(robot: Robot, held: ObjectSpec, target_id: int) -> np.ndarray | None:
    """(x, y) m where the held object is set down to be taken again (see SET_DOWN_RADII), or None
    where no such point is free."""
    world = robot.world
    x, y, _ = world.object_position(target_id)
    azimuth = math.atan2(y, x)
    others = footprints(world, held.id)
    _, _, radius = footprint(held)
    best: tuple[float, float, np.ndarray] | None = None
    steps = int(round(SET_DOWN_SPREAD / SET_DOWN_STEP))
    for r in SET_DOWN_RADII:
        for k in range(-steps, steps + 1):
            a = azimuth + k * SET_DOWN_STEP
            point = r * np.array([math.cos(a), math.sin(a)])
            if not layout.in_workspace(float(point[0]), float(point[1])):
                continue
            room = min(
                (float(np.linalg.norm(point - c)) - rc - radius for c, rc in others),
                default=ENOUGH_ROOM,
            )
            if room < PUT_DOWN_MARGIN:
                continue
            key = (min(room, ENOUGH_ROOM), -abs(k))
            if best is None or key > best[:2]:
                best = (*key, point)
    return None if best is None else best[2]


def regrasp(
    robot: Robot,
    held: int,
    target_id: int,
    after: Sequence[ObjectSpec],
    failed: SkillResult,
    avoid: Family | None = None,
) -> SkillResult:
    """Sets the held object down and picks it again (not by the grip `avoid`) with a grasp
    rehearsed with the place on `target_id` (`after`: what is to follow onto it, `sim.place`);
    the place's result when that worked, else `failed` (the place's own failure) with the world
    as it was."""
    world = robot.world
    spec = world.spec(held)
    point = set_down_point(robot, spec, target_id)
    if point is None:
        return failed

    def pick_then_place(pick: Attempt) -> SkillResult:
        picked = pick()
        if not picked.ok:
            return picked
        placed = robot._rehearse(robot._place_plans(held, target_id, after), REGRASP_PLACES)
        return replace(placed, knocked=picked.knocked + placed.knocked) if placed.ok else placed

    def plans() -> Iterator[Attempt | SkillResult]:
        for plan in robot._pick_plans(spec, avoid):
            yield plan if not callable(plan) else partial(pick_then_place, plan)

    def attempt() -> SkillResult:
        if set_down(robot, held, point) is None:
            return failed  # `Robot._try` puts this rehearsal back
        return robot._rehearse(plans(), REGRASP_PICKS)

    result = robot._try(attempt)
    if result.ok:
        return replace(result, object_id=target_id)
    return failed
