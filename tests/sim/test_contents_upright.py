"""What lay on or in a target may shift while another object is put beside it, but a place
after which it has fallen over is no success (`sim.skills.Robot._run_place`, `fell_over`)."""

from __future__ import annotations

import pytest

from sim import SceneConfig, World
from sim.skills import Robot
from sim.support import STANDS_ON, leans


def _lean(world: World, object_id: int) -> float:
    return leans(world.object_pose(object_id)[1])


@pytest.mark.slow
def test_a_cup_knocked_over_on_the_plate_fails_the_place() -> None:
    """bench --beyond seed 281, "move every cup on the purple plate": the black and the purple
    cup stood on the plate; putting the orange cup beside them knocked the purple one over on
    the plate, and the place was reported done ("All four cups are on the purple plate"): it
    stayed on the plate, so it did not count as knocked."""
    with World(SceneConfig(seed=281, objects=8)) as world:
        robot = Robot(world)
        cups, plate = (7, 6, 5, 8), 3
        assert {world.spec(i).category for i in cups} == {"cup"}
        assert world.spec(plate).category == "plate"
        for k in range(2):
            robot.home()
            assert robot.pick(cups[k]).ok
            assert robot.place(plate, after=cups[k + 1 :]).ok
        assert max(_lean(world, i) for i in cups[:2]) < STANDS_ON
        robot.home()
        assert robot.pick(cups[2]).ok
        placed = robot.place(plate, after=cups[3:])
        fallen = [i for i in cups[:2] if _lean(world, i) > STANDS_ON]
        assert not (placed.ok and fallen), f"reported ok with cups {fallen} fallen over"
        if not placed.ok:
            assert placed.reason is not None
            assert max(_lean(world, i) for i in cups[:2]) < STANDS_ON  # nothing moved
            assert robot.holding == cups[2]
