"""The simulated robot as the dialogue sees it (app.bridge.robot_adapter), for issue 31: which
object a point means when one lies in another, the positions actions report, and "put it back"
(pick, place, pick again where the place left it, put down where it was picked from)."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from app.bench.robot import choose
from app.bridge.robot_adapter import SimDialogRobot
from sim import ObjectSpec, Robot, SceneConfig, World, create_body

# Seed 7 (8 objects): the small black block (2), the large yellow bowl (4).
BLOCK, BOWL = 2, 4


@pytest.fixture
def adapter() -> Iterator[SimDialogRobot]:
    """Seed 7 with the small block lying in the bowl, at its centre, settled."""
    with World(SceneConfig(seed=7, objects=8)) as world:
        bowl = np.asarray(world.object_position(BOWL))
        p.resetBasePositionAndOrientation(
            world.bodies[BLOCK],
            (bowl[0], bowl[1], 0.03),
            (0, 0, 0, 1),
            physicsClientId=world.client,
        )
        world.settle(720)
        robot = SimDialogRobot(world)
        yield robot
        robot.close()


def test_a_place_at_the_bowl_means_the_bowl_not_the_block_lying_in_it(
    adapter: SimDialogRobot,
) -> None:
    world = adapter.world
    block = world.object_position(BLOCK)
    assert world.spec(BLOCK).category == "block" and world.spec(BOWL).category == "bowl"
    # A point at the block: the block is what is there ...
    assert adapter.identify(block) == BLOCK
    # ... but a place or a pointing there means the bowl the block lies in.
    assert adapter._target(block, 0.0) == BOWL
    assert adapter.relation_at(block) == "in"


def test_identify_tells_the_block_from_the_bowl_by_the_grounded_extent(
    adapter: SimDialogRobot,
) -> None:
    bowl = adapter.world.object_position(BOWL)
    block_half = 0.5 * adapter.world.spec(BLOCK).dims[0]
    bowl_half = 0.5 * adapter.world.spec(BOWL).dims[0]
    assert adapter.identify(bowl, block_half) == BLOCK
    assert adapter.identify(bowl, bowl_half) == BOWL
    assert adapter.identify((bowl[0] + 0.5, bowl[1], 0.0)) is None  # nothing there


@pytest.mark.slow
def test_put_back_through_the_adapter_reports_positions_and_ends_where_it_was() -> None:
    with World(SceneConfig(seed=7, objects=8)) as world:
        robot = Robot(world)
        adapter = SimDialogRobot(world, robot)
        pair = choose(world, robot)
        assert pair is not None
        pick_id, target_id = pair
        where = world.object_position(pick_id)
        picked = adapter.pick_at(where)
        assert picked.ok and picked.object_id == pick_id
        assert picked.position is not None and np.allclose(picked.position, where)
        placed = adapter.place_at(world.object_position(target_id))
        assert placed.ok and placed.object_id == pick_id, placed.reason
        assert placed.position is not None
        assert np.allclose(placed.position, world.object_position(pick_id))
        assert np.linalg.norm(np.subtract(placed.position, where)[:2]) > 0.05  # it moved
        again = adapter.pick_at(placed.position)  # the object on the target, not the target
        assert again.ok and again.object_id == pick_id, again.reason
        back = adapter.put_down_at(picked.position)
        adapter.close()
        assert back.ok and back.object_id == pick_id, back.reason
        assert back.position is not None
        assert np.linalg.norm(np.subtract(back.position, where)[:2]) < 0.02
        assert adapter.holding is None
        nothing = adapter.put_down_at(where)
        assert not nothing.ok and nothing.reason == "not holding anything"


def test_relation_at_says_a_bowl_that_holds_a_can_has_no_room_for_a_second() -> None:
    """Capacity (sim.support.no_room) as the dialogue hears it, before the arm moves: a large
    bowl with a can standing in it, asked for a second can (the one on the table, as if held)."""
    bowl = ObjectSpec(1, "bowl", "blue", "large", 0.40, -0.20, 0.0, (0.17, 0.17, 0.07))
    can = ObjectSpec(2, "can", "red", "medium", 0.40, -0.20, 0.0, (0.066, 0.066, 0.122))
    other = ObjectSpec(3, "can", "green", "small", 0.45, 0.20, 0.0, (0.058, 0.058, 0.09))
    with World(SceneConfig(seed=0, objects=1)) as world:
        for body in world.bodies.values():
            p.removeBody(body, physicsClientId=world.client)
        world.specs = [bowl, can, other]
        world.bodies = {s.id: create_body(world.client, s) for s in world.specs}
        p.resetBasePositionAndOrientation(
            world.bodies[can.id],
            (bowl.x, bowl.y, 0.075),
            (0, 0, 0, 1),
            physicsClientId=world.client,
        )
        world.settle(720)
        robot = SimDialogRobot(world)
        try:
            robot.robot.holding = other.id  # asked as if held: relation_at only reads the id
            why = robot.relation_at((bowl.x + 0.07, bowl.y, 0.05))
        finally:
            robot.close()
    assert why == (
        "the blue bowl already holds the red can: the green can would not stand beside it on "
        "the floor of the blue bowl"
    )
