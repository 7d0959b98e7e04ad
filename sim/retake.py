"""Taking the object again when every put down left it standing off the spot.

A grip the object was taken by out of a container or off a top can hold it loosely: on the way
to the table it shifts in the fingers, and put down it ends 2-4 cm from the spot asked for (bench
--beyond seed 41: a box taken off a plate slid 3 cm in every rehearsal). Picked from the table,
it is held as a scene's objects are first picked. So when no
rehearsed put down keeps it within `sim.support.PUT_DOWN_TOLERANCE` of a spot, `retake` sets it
down, picks it again from where it stands and puts it down at the spots once more. Set down is
the rehearsed put down that left it standing on the table nearest the spot, as that rehearsal
ended (`standing_ends` saves them; unwatched only: a viewer would see the arm jump): run once
more from the same start, a swinging grip ends otherwise (spent seed 2797: a cup taken off a box
stood 6-7 cm off in two rehearsals, and fell over when the first was run again). Where none
stood, or the arm is watched, it is set down by the first hover pose (`set_down`), and kept
where it then stands on the table (`stands_on_table`: carried by the table, upright, let go of,
nothing knocked). All of it is one rehearsal (`Robot._try`): kept only when the last put down
passes its check; otherwise the world is as it was, the object still held, and the first put
down's failure is the answer.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass, replace
from functools import partial
from typing import TYPE_CHECKING

import numpy as np

from sim.place import Hover
from sim.put_down import PUT_DOWN_BLOCKED, free_spots, table_hovers
from sim.rehearsal import Saved
from sim.result import FELL, SkillResult
from sim.support import check_on_table

if TYPE_CHECKING:
    from sim.skills import Attempt, Robot
    from sim.transit import NoWay

RETAKE_PUT_DOWNS = 3  # put downs rehearsed once it is taken again


@dataclass(frozen=True)
class Stood:
    """A rehearsed put down that left the object standing on the table off the spot: how far
    (m) from the spot, its result and the world as it ended (`Saved`)."""

    off: float
    result: SkillResult
    end: Saved


def stands_on_table(robot: Robot, held: int, down: SkillResult) -> bool:
    """Whether a put down let go of the object and left it standing on the table wherever it
    ended (upright, carried by the table, nothing knocked)."""
    world = robot.world
    if down.knocked or robot.holding is not None or world.off_table(held):
        return False
    return down.ok or check_on_table(world, held, np.asarray(world.object_position(held))[:2]).ok


def standing_ends(
    robot: Robot, held: int, xy: np.ndarray, plans: Iterable[Attempt | SkillResult],
    stood: list[Stood],
) -> Iterator[Attempt | SkillResult]:  # fmt: skip
    """The put downs `plans`, each saving its end to `stood` where it failed with the object
    standing on the table off the spot `xy` (x, y m). The caller frees them."""

    def saving(plan: Attempt) -> SkillResult:
        down = plan()
        if not down.ok and stands_on_table(robot, held, down):
            off = float(np.linalg.norm(robot.world.object_position(held)[:2] - xy))
            stood.append(Stood(off, down, Saved(robot.world, robot.quiet_arm, robot.hand)))
        return down

    for plan in plans:
        yield plan if isinstance(plan, SkillResult) else partial(saving, plan)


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
    return down if stands_on_table(robot, held, down) else None


def retake(
    robot: Robot, held: int, xy: np.ndarray, failed: SkillResult, stood: Sequence[Stood] = ()
) -> SkillResult:
    """Set the held object down near `xy` (x, y m) however it ends (as the one of `stood`
    nearest the spot ended, where there is one), take it again from the table and put it down at
    `xy` (or the nearest free spot) once more; that put down's result when it worked, else
    `failed` with the world as it was."""
    world = robot.world
    spec = world.spec(held)

    def hovers(limit: int) -> list[Hover]:
        assert robot._held_offset is not None
        spots = free_spots(world, spec, xy)
        args = (world, robot.quiet_arm, robot.kin, robot.transit, spec, robot._held_offset)
        found = [h for h in table_hovers(*args, spots, PUT_DOWN_BLOCKED) if isinstance(h, Hover)]
        return found[:limit]

    def attempt() -> SkillResult:
        if stood:
            nearest = min(stood, key=lambda s: s.off)
            robot.hand = nearest.end.restore()
            robot._released = None  # taken again as the paper's rule says, not as it was held
            down: SkillResult | None = nearest.result
        else:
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


def put_down_rehearsed(
    robot: Robot, held: int, spot: np.ndarray, hovers: Iterable[Hover | NoWay], limit: int
) -> SkillResult:
    """The put downs of the held object over `hovers` (at the spot (x, y) m or the free spots
    round it) rehearsed, at most `limit`, the first that passes kept; where each left it off the
    spot (or knocked it over), `retake`, with the ends of those that left it standing off the
    spot saved for it (`standing_ends`, unwatched only)."""
    plans = robot._release_plans(held, None, hovers)
    stood: list[Stood] = []
    try:
        if robot.arm is robot.quiet_arm:
            plans = standing_ends(robot, held, spot, plans, stood)
        result = robot._rehearse(plans, limit)
        if result.ok or result.cause != FELL:
            return result
        return retake(robot, held, spot, result, stood)
    finally:
        for each in stood:
            each.end.free()
