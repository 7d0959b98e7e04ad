"""sim.support on real pybullet scenes: what holds an object up decides whether a place counts."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from sim import ObjectSpec, SceneConfig, World, create_body
from sim.skills import Robot
from sim.support import check_support, place_relation, poses, refusal

PLATE = ObjectSpec(1, "plate", "blue", "medium", 0.35, 0.0, 0.3, (0.19, 0.19, 0.019))
BLOCK = ObjectSpec(2, "block", "red", "medium", 0.35, 0.25, 0.0, (0.045, 0.045, 0.045))
BOWL = ObjectSpec(3, "bowl", "blue", "large", 0.30, -0.25, 0.0, (0.17, 0.17, 0.07))
CUP = ObjectSpec(4, "cup", "green", "small", 0.45, -0.2, 0.0, (0.062, 0.062, 0.075))
BALL = ObjectSpec(5, "ball", "yellow", "large", 0.45, 0.2, 0.0, (0.09, 0.09, 0.09))


@pytest.fixture
def world() -> Iterator[World]:
    """A world without the arm holding exactly PLATE, BLOCK, BOWL, CUP and BALL, settled."""
    with World(SceneConfig(seed=0, objects=1), robot=False) as w:
        for body in w.bodies.values():
            p.removeBody(body, physicsClientId=w.client)
        w.specs = [PLATE, BLOCK, BOWL, CUP, BALL]
        w.bodies = {s.id: create_body(w.client, s) for s in w.specs}
        w.settle()
        yield w


def _put(world: World, object_id: int, xyz: tuple[float, float, float], tilt: float = 0.0) -> None:
    """Sets the object down at xyz (tilted about world x by tilt rad) and lets it settle."""
    orn = p.getQuaternionFromEuler((tilt, 0.0, 0.0))
    p.resetBasePositionAndOrientation(
        world.bodies[object_id], xyz, orn, physicsClientId=world.client
    )
    world.settle(720)


def test_block_on_a_plate_passes(world: World) -> None:
    before = poses(world)
    _put(world, 2, (PLATE.x + 0.02, PLATE.y, 0.011 + 0.0225 + 0.002))
    verdict = check_support(world, 2, 1, before)
    assert verdict.ok, verdict.reason
    assert verdict.relation == "on"
    assert verdict.carried["1"] > 0.9 and "table" not in verdict.carried


def test_block_beside_a_plate_on_the_table_fails_with_fell_onto_the_table(world: World) -> None:
    before = poses(world)
    _put(world, 2, (PLATE.x, PLATE.y + 0.095 + 0.024, 0.0226))  # against the plate's edge
    verdict = check_support(world, 2, 1, before)
    assert not verdict.ok
    assert verdict.reason == "it fell onto the table"


def test_block_in_a_bowl_passes(world: World) -> None:
    before = poses(world)
    _put(world, 2, (BOWL.x, BOWL.y, 0.005 + 0.0225 + 0.003))
    verdict = check_support(world, 2, 3, before)
    assert verdict.ok, verdict.reason
    assert verdict.relation == "in"


def test_knocked_over_target_fails(world: World) -> None:
    before = poses(world)
    _put(world, 3, (BOWL.x, BOWL.y, 0.036), tilt=math.pi)  # the bowl upside down
    _put(world, 2, (BOWL.x, BOWL.y, 0.071 + 0.0225 + 0.003))
    verdict = check_support(world, 2, 3, before)
    assert not verdict.ok
    assert verdict.reason == "it knocked the blue bowl over"


def test_pushed_target_fails(world: World) -> None:
    before = poses(world)
    p.resetBasePositionAndOrientation(
        world.bodies[1],
        (PLATE.x + 0.04, PLATE.y, 0.0095),
        p.getQuaternionFromEuler((0.0, 0.0, PLATE.yaw)),
        physicsClientId=world.client,
    )
    _put(world, 2, (PLATE.x + 0.04, PLATE.y, 0.011 + 0.0225 + 0.002))
    verdict = check_support(world, 2, 1, before)
    assert not verdict.ok and verdict.reason == "it pushed the blue plate 4 cm"


def test_ball_on_a_cup_rests_on_the_rim(world: World) -> None:
    before = poses(world)
    _put(world, 5, (CUP.x, CUP.y, 0.075 + 0.045 - 0.01))
    verdict = check_support(world, 5, 4, before)
    assert not verdict.ok
    assert verdict.reason == "it is resting on the rim of the green cup"


def test_place_relations_name_containers_flat_tops_and_refusals() -> None:
    assert [place_relation(c) for c in ("bowl", "cup", "mug")] == ["in"] * 3
    assert [place_relation(c) for c in ("plate", "box", "block", "can")] == ["on"] * 4
    assert place_relation("ball") is None and place_relation("bottle") is None
    assert refusal(BLOCK, BALL) == "a ball cannot hold anything"
    assert refusal(BALL, CUP) == "the yellow ball is too big to go in the green cup"
    assert refusal(BLOCK, BOWL) is None
    # A top far narrower than the object: refused; one a little narrower is not.
    too_wide = "the blue bowl is too wide to stand on the red block (17 cm on 4 cm)"
    assert refusal(BOWL, BLOCK) == too_wide
    assert refusal(CUP, BLOCK) is None and refusal(BOWL, PLATE) is None


def test_ball_target_is_refused_before_the_arm_moves() -> None:
    with World(SceneConfig(seed=8, objects=3)) as world:
        assert [s.category for s in world.specs] == ["ball", "block", "ball"]
        robot = Robot(world)
        assert robot.pick(2).ok
        steps, q = robot.arm.steps, robot.arm.q()
        result = robot.place(3)
        assert not result.ok and result.reason == "a ball cannot hold anything"
        assert robot.arm.steps == steps and np.array_equal(robot.arm.q(), q)
        assert robot.holding == 2
        robot.close()
