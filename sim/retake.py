"""Taking the object again when every put down left it standing off the spot.

A grip the object was taken by out of a container or off a top can hold it loosely: on the way
to the table it shifts in the fingers, and put down it ends 2-4 cm from the spot asked for (bench
--beyond seed 41: a box taken off a plate slid 3 cm in every rehearsal). Picked from the table,
it is held as a scene's objects are first picked. So when no
rehearsed put down keeps it within `sim.support.PUT_DOWN_TOLERANCE` of a spot, `retake` sets it
down at the first spot anyway, and where it then stands on the table (`check_on_table` at where
it ended: carried by the table, upright, nothing knocked), picks it again from there and puts it
down at the spots once more. All of it is one rehearsal (`Robot._try`): kept only when the last
put down passes its check; otherwise the world is as it was, the object still held, and the
first put down's failure is the answer.
"""

from __future__ import annotations

from dataclasses import replace
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from sim.place import Hover
from sim.put_down import PUT_DOWN_BLOCKED, free_spots, table_hovers
from sim.support import check_on_table

if TYPE_CHECKING:
    from sim.skills import Robot, SkillResult

RETAKE_PUT_DOWNS = 3  # put downs rehearsed once it is taken again


def set_down(robot: Robot, held: int, xy: np.ndarray) -> SkillResult | None:
    """Sets the held object down by the first hover pose over the free spots nearest `xy` (x, y
    m), without rehearsing it: the put down's result (ok where it stands at its spot) when it
    stands on the table wherever it ended (upright, carried by the table, let go of, nothing
    knocked), else None. Run inside a rehearsal: on None, the caller's `Robot._try` puts the
    world back."""
    world = robot.world
    spec = world.spec(held)
    assert robot._held_offset is not None
    args = (world, robot.quiet_arm, robot.kin, robot.transit, spec, robot._held_offset)
    hovers = table_hovers(*args, free_spots(world, spec, xy), PUT_DOWN_BLOCKED)
    way = next((h for h in hovers if isinstance(h, Hover)), None)
    if way is None:
        return None
    down = robot._run_place(held, None, way)
    robot._released = None  # taken again as the paper's rule says, not as it was held
    if down.knocked or robot.holding is not None or world.off_table(held):
        return None
    if down.ok or check_on_table(world, held, np.asarray(world.object_position(held))[:2]).ok:
        return down
    return None


def retake(robot: Robot, held: int, xy: np.ndarray, failed: SkillResult) -> SkillResult:
    """Set the held object down near `xy` (x, y m) however it ends, take it again from the
    table and put it down at `xy` (or the nearest free spot) once more; that put down's result
    when it worked, else `failed` with the world as it was."""
    world = robot.world
    spec = world.spec(held)

    def hovers(limit: int) -> list[Hover]:
        assert robot._held_offset is not None
        spots = free_spots(world, spec, xy)
        args = (world, robot.quiet_arm, robot.kin, robot.transit, spec, robot._held_offset)
        found = [h for h in table_hovers(*args, spots, PUT_DOWN_BLOCKED) if isinstance(h, Hover)]
        return found[:limit]

    def attempt() -> SkillResult:
        down = set_down(robot, held, xy)
        if down is None:
            return failed  # `Robot._try` puts this rehearsal back
        if down.ok:
            return down
        picked = robot.pick(held)
        if not picked.ok:
            return failed
        plans = (partial(robot._run_place, held, None, h) for h in hovers(RETAKE_PUT_DOWNS))
        result = robot._rehearse(plans, RETAKE_PUT_DOWNS)
        if not result.ok:
            return failed
        return replace(result, knocked=picked.knocked + result.knocked)

    if not free_spots(world, spec, xy):
        return failed
    result = robot._try(attempt)
    return result if result.ok else failed
