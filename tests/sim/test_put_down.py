"""Putting the held object down on the table ("put it back"): where it may go (sim.put_down), the
check that it stands there (sim.support.check_on_table), and the whole put back on the arm."""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np
import pybullet as p
import pytest

from sim import ObjectSpec, SceneConfig, World, create_body
from sim.mico import HOME
from sim.objects import footprint
from sim.place import Hover
from sim.put_down import NO_ROOM, PUT_DOWN_MARGIN, free_spots
from sim.release import AIM_MAX, AIM_MIN, _aim
from sim.retake import retake
from sim.skills import FELL, REFUSED, Robot, SkillResult
from sim.support import PUT_DOWN_TOLERANCE, check_on_table

BOX = ObjectSpec(1, "box", "blue", "large", 0.35, 0.0, 0.3, (0.15, 0.10, 0.08))
CUP = ObjectSpec(2, "cup", "red", "medium", 0.35, 0.2, 0.0, (0.072, 0.072, 0.09))
CAN = ObjectSpec(3, "can", "green", "medium", 0.40, -0.2, 0.0, (0.066, 0.066, 0.122))


@pytest.fixture
def world() -> Iterator[World]:
    """A world without the arm holding exactly BOX, CUP and CAN, settled."""
    with World(SceneConfig(seed=0, objects=1), robot=False) as w:
        for body in w.bodies.values():
            p.removeBody(body, physicsClientId=w.client)
        w.specs = [BOX, CUP, CAN]
        w.bodies = {s.id: create_body(w.client, s) for s in w.specs}
        w.settle()
        yield w


def _put(world: World, object_id: int, xyz: tuple[float, ...], tilt: float = 0.0) -> None:
    orn = p.getQuaternionFromEuler((tilt, 0.0, 0.0))
    p.resetBasePositionAndOrientation(
        world.bodies[object_id], xyz, orn, physicsClientId=world.client
    )
    world.settle(720)


def test_a_cup_standing_where_it_was_put_passes(world: World) -> None:
    verdict = check_on_table(world, CUP.id, np.array([CUP.x + 0.01, CUP.y]))
    assert verdict.ok, verdict.reason
    assert verdict.carried["table"] > 0.9


def test_a_cup_too_far_from_its_spot_fails_with_how_far(world: World) -> None:
    verdict = check_on_table(world, CUP.id, np.array([CUP.x + 0.03, CUP.y]))
    assert not verdict.ok
    assert verdict.reason == "it slid 3 cm from where it was put down"
    assert PUT_DOWN_TOLERANCE < 0.02  # what passes is within the 2 cm "put it back" asks


def test_a_cup_lying_on_its_side_fell_over(world: World) -> None:
    _put(world, CUP.id, (CUP.x, CUP.y, 0.04), tilt=np.pi / 2)
    verdict = check_on_table(world, CUP.id, np.array([CUP.x, CUP.y]))
    assert not verdict.ok
    assert verdict.reason == "it fell over on the table"


def test_a_cup_on_the_box_is_not_on_the_table(world: World) -> None:
    _put(world, CUP.id, (BOX.x, BOX.y, BOX.dims[2] + 0.5 * CUP.dims[2] + 0.002))
    verdict = check_on_table(world, CUP.id, np.array([BOX.x, BOX.y]))
    assert not verdict.ok
    assert verdict.reason == "it ended on the blue box, not on the table"


def test_a_free_spot_is_the_point_asked_for_or_the_nearest_with_room(world: World) -> None:
    cup = world.spec(CUP.id)
    asked = free_spots(world, cup, (CUP.x, CUP.y))  # its own place, nothing there but itself
    assert np.allclose(asked[0], (CUP.x, CUP.y))
    taken = free_spots(world, cup, (BOX.x, BOX.y))  # where the box stands: beside it
    assert taken
    _, _, r_cup = footprint(cup)
    _, _, r_box = footprint(BOX)
    gap = float(np.linalg.norm(taken[0] - (BOX.x, BOX.y)))
    assert r_cup + r_box + PUT_DOWN_MARGIN <= gap <= r_cup + r_box + PUT_DOWN_MARGIN + 0.02
    distances = [float(np.linalg.norm(s - (BOX.x, BOX.y))) for s in taken]
    assert all(b >= a - 1e-9 for a, b in zip(distances, distances[1:], strict=False))
    assert free_spots(world, cup, (2.0, 0.0)) == []  # far out of reach: nowhere


@pytest.mark.slow
def test_put_back_after_a_place_in_a_bowl_stands_within_2_cm_of_where_it_was() -> None:
    # Seed 0 (8 objects): the white bottle (8) into the gray bowl (5), picked out again, put back.
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        where = np.asarray(world.object_position(8))
        others = {i: np.asarray(world.object_position(i)) for i in world.bodies if i != 8}
        refused = robot.put_down(where[:2])
        assert not refused.ok and refused.cause == REFUSED
        picked, placed = robot.pick_and_place(8, 5)
        assert picked.ok and placed.ok, placed.reason
        assert robot.pick(8).ok
        down = robot.put_down(where[:2])
        robot.close()
        assert down.ok, down.reason
        assert robot.holding is None and not down.knocked
        assert float(np.linalg.norm(np.asarray(world.object_position(8))[:2] - where[:2])) < 0.02
        assert check_on_table(world, 8, where[:2]).ok
        for i, before in others.items():
            assert np.linalg.norm(np.asarray(world.object_position(i)) - before) < 0.02


def test_no_room_is_said_in_words() -> None:
    assert NO_ROOM == "there is no free spot on the table near there"


def test_the_descent_goes_aside_to_the_spot_by_where_the_object_hangs(world: World) -> None:
    # The cup stands at (0.35, 0.2); hovering over a spot 1.5 cm from it, the way down goes the
    # 1.5 cm aside; within AIM_MIN of it, or further than AIM_MAX, straight down.
    def hover(dx: float) -> Hover:
        spot = np.array([CUP.x + dx, CUP.y])
        return Hover(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(6), np.zeros((1, 6)),
                     0.05, spot)  # fmt: skip

    aside = _aim(world, CUP, hover(0.015))
    assert aside is not None and np.allclose(aside, (0.015, 0.0, 0.0), atol=0.002)
    assert _aim(world, CUP, hover(0.5 * AIM_MIN)) is None
    assert _aim(world, CUP, hover(AIM_MAX + 0.01)) is None


def test_the_descent_aims_the_base_of_a_tilted_object_at_the_spot(world: World) -> None:
    # A cup held from above swings in the fingers: hanging 15 degrees over about x with its
    # centre right over the spot, its base is 9 cm / 2 * sin(15 deg) = 1.2 cm off along y, and the
    # way down goes that far aside so that the base, where the cup will stand, meets the spot.
    _put(world, CUP.id, (CUP.x, CUP.y, 0.2), tilt=math.radians(15))
    base = np.array([CUP.x, CUP.y + 0.5 * CUP.dims[2] * math.sin(math.radians(15))])
    spot = np.array([CUP.x, CUP.y])
    hover = Hover(np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]), np.zeros(6), np.zeros((1, 6)),
                  0.05, spot)  # fmt: skip
    aside = _aim(world, CUP, hover)
    assert aside is not None and np.allclose(aside[:2], spot - base, atol=0.001)
    assert abs(aside[1]) > 0.01


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "ball", "target"), [(18, 2, 7), (49, 4, 7)])
def test_a_ball_taken_out_again_is_put_back_within_2_cm(seed: int, ball: int, target: int) -> None:
    # Seed 18: the white ball out of the orange bowl; seed 49: the purple ball off the yellow
    # plate. In bench --beyond's dialogues (the arm pointing first) the ball was held 1.2 cm above
    # its centre and fell out on the way (18), or shifted 2 cm in the fingers and was set down
    # 2 cm off (49); this sequence of the arm alone passed before too: it guards that the rules
    # for balls (sim.grip, sim.place._uprights, sim.release._aim) keep such a put back within 2 cm.
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        assert world.spec(ball).category == "ball"
        where = np.asarray(world.object_position(ball))
        assert robot.pick(ball).ok
        assert robot.place(target).ok
        robot.home()
        assert robot.pick(ball).ok
        down = robot.put_down(where[:2])
        robot.close()
        assert down.ok, down.reason
        assert float(np.linalg.norm(np.asarray(world.object_position(ball))[:2] - where[:2])) < 0.02


@pytest.mark.slow
def test_retake_sets_it_down_takes_it_again_and_puts_it_down_at_the_spot() -> None:
    # Seed 0 (8 objects): the white bottle (8), held, is set down where it was, taken again from
    # the table and put down there once more; asked for a point off the table, nothing moves.
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        where = np.asarray(world.object_position(8))
        assert robot.pick(8).ok
        failed = SkillResult(False, None, "it slid 3 cm from where it was put down", 8, FELL)
        held_at = np.asarray(world.object_position(8))
        assert retake(robot, 8, np.array([2.0, 2.0]), failed) is failed
        assert robot.holding == 8
        assert np.allclose(world.object_position(8), held_at, atol=0.005)
        result = retake(robot, 8, where[:2], failed)
        robot.close()
        assert result.ok, result.reason
        assert robot.holding is None
        off = float(np.linalg.norm(np.asarray(world.object_position(8))[:2] - where[:2]))
        assert off <= PUT_DOWN_TOLERANCE


@pytest.mark.slow
def test_an_object_the_robot_put_somewhere_is_taken_again_as_it_was_held() -> None:
    """Scene 51: the 8.7 cm purple can (the rule takes a can under 8.8 cm from above) is taken
    from the front, where no top-down grasp held it on the table, and put onto the gray can.
    Taken again from there ("put it back"), the grasp tried first is the kind that carried it
    there: from the front, it holds at once (the rule's top-down grips, tried first before,
    pushed it off the can in every rehearsal and the pick's budget ran out before the front)."""
    with World(SceneConfig(seed=51, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(6).ok
        held_by = robot._held_family
        assert held_by is not None and held_by[0] == "forward"
        assert robot.place(1).ok
        assert robot.grasp_kind(world.spec(6)) == "top-down"  # the rule's kind for its height
        assert robot.home().ok
        again = robot.pick(6)
        assert again.ok, again.reason
        assert again.grasp == "forward" and again.rehearsals == 1
        robot.close()


@pytest.mark.slow
def test_a_pick_that_lifts_what_the_object_stands_in_says_so() -> None:
    # Spent seed 2761: the blue ball (6, 6.5 cm) put in the black mug (4, 8.2 cm): no finger fits
    # between them, and every grasp closes on the mug's wall and lifts the mug with the ball in
    # it. The robot says that, not that the ball "slipped out of the gripper"; nothing moves.
    with World(SceneConfig(seed=2761, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(6).ok
        assert robot.place(4).ok
        robot.home()
        mug = np.asarray(world.object_position(4))
        result = robot.pick(6)
        robot.close()
        assert not result.ok and robot.holding is None
        assert result.reason == "the fingers caught the black mug and lifted it too", result.reason
        assert np.allclose(world.object_position(4), mug, atol=1e-4)


@pytest.mark.slow
def test_after_a_put_down_from_the_front_low_by_a_bowl_the_arm_goes_home() -> None:
    # Seed 245: the black bottle (7) put on the blue block (1), taken again and put back. Let go
    # of from the front, low over the table, the hand finds no line straight up and no way round
    # the white bowl beside it: it goes back up the way it came down, then home. Before, the put
    # down was done with the arm left there by the bottle, where the next command starts.
    with World(SceneConfig(seed=245, objects=8)) as world:
        robot = Robot(world)
        where = np.asarray(world.object_position(7))
        picked, placed = robot.pick_and_place(7, 1)
        assert picked.ok and placed.ok, placed.reason
        assert robot.pick(7).ok
        down = robot.put_down(where[:2])
        home = float(np.abs(robot.arm.q() - HOME).max()) < 0.1
        robot.close()
        assert down.ok, down.reason
        assert home, "the arm was left where it let go"
        assert float(np.linalg.norm(np.asarray(world.object_position(7))[:2] - where[:2])) < 0.02
