"""Whether a target that holds objects already can take one more (sim.support.no_room), asked of
a whole set before the arm moves (sim.set_refusal) and of the held object and the target's
contents now (Robot.place_refusal, which the dialogue's relation_at says)."""

from __future__ import annotations

from collections.abc import Iterator

import pybullet as p
import pytest

from sim import ObjectSpec, SceneConfig, World, create_body, set_refusal
from sim.support import no_room, refusal, refusal_now

BOWL = ObjectSpec(1, "bowl", "blue", "large", 0.30, -0.25, 0.0, (0.17, 0.17, 0.07))
PLATE = ObjectSpec(2, "plate", "white", "medium", 0.35, 0.05, 0.0, (0.19, 0.19, 0.019))
CAN = ObjectSpec(3, "can", "red", "medium", 0.45, 0.10, 0.0, (0.066, 0.066, 0.122))
CAN2 = ObjectSpec(4, "can", "green", "small", 0.45, 0.20, 0.0, (0.058, 0.058, 0.09))
BALLS = [
    ObjectSpec(5 + k, "ball", "white", "large", 0.5, -0.1 + 0.1 * k, 0.0, (0.09, 0.09, 0.09))
    for k in range(3)
]
BLOCKS = [
    ObjectSpec(8 + k, "block", "red", "small", 0.55, 0.1 * k, 0.0, (0.035, 0.035, 0.035))
    for k in range(2)
]
BOX = ObjectSpec(10, "box", "yellow", "small", 0.6, 0.2, 0.0, (0.08, 0.06, 0.05))
BOX2 = ObjectSpec(11, "box", "white", "medium", 0.6, 0.3, 0.0, (0.12, 0.08, 0.065))


def test_one_tall_object_stands_in_a_bowl_but_not_a_second_beside_it() -> None:
    assert refusal(CAN, BOWL) is None and set_refusal([CAN], BOWL) is None
    why = refusal(CAN2, BOWL, [CAN])
    assert why == (
        "the blue bowl already holds the red can: the green can would not stand beside it "
        "on the floor of the blue bowl"
    )
    assert set_refusal([CAN, CAN2], BOWL) == why.replace("already holds", "would already hold")


def test_balls_settle_on_what_a_bowl_holds_and_small_blocks_lie_side_by_side() -> None:
    assert set_refusal(BALLS, BOWL) is None
    assert set_refusal(BLOCKS, BOWL) is None
    assert no_room(BLOCKS[1], BOWL, [CAN]) is None  # a block beside a can: not tall, it fits


def test_two_boxes_do_not_fit_side_by_side_in_a_bowl() -> None:
    why = set_refusal([BOX, BOX2], BOWL)
    assert why is not None and "the white box would not fit beside it" in why


def test_a_flat_top_takes_what_its_area_holds() -> None:
    assert set_refusal([CAN, CAN2], PLATE) is None
    nine = [CAN] * 9  # 9 x 34 cm2 of footprint on a 284 cm2 plate
    why = set_refusal(nine, PLATE)
    assert why is not None and why.endswith("there is no room left on it for the red can")


def test_what_cannot_take_one_member_refuses_the_set() -> None:
    assert set_refusal([CAN, BALLS[0]], BALLS[1]) == "a ball cannot hold anything"
    assert set_refusal([], BOWL) is None


@pytest.fixture
def world() -> Iterator[World]:
    """A world without the arm: the bowl with the red can standing in it, the green can beside."""
    with World(SceneConfig(seed=0, objects=1), robot=False) as w:
        for body in w.bodies.values():
            p.removeBody(body, physicsClientId=w.client)
        w.specs = [BOWL, CAN, CAN2]
        w.bodies = {s.id: create_body(w.client, s) for s in w.specs}
        on_floor = (BOWL.x, BOWL.y, 0.5 * CAN.dims[2] + 0.01)
        p.resetBasePositionAndOrientation(
            w.bodies[CAN.id], on_floor, (0, 0, 0, 1), physicsClientId=w.client
        )
        w.settle(720)
        yield w


def test_the_world_refusal_counts_what_the_target_holds_now(world: World) -> None:
    why = refusal_now(world, CAN2.id, BOWL.id)
    assert why is not None and why.startswith("the blue bowl already holds the red can: ")
    assert refusal_now(world, CAN.id, BOWL.id) is None  # the can in it is the held one
