"""Placing a set, one object after another, into or onto the same target: what the target already
holds counts as part of it (sim.support), the next object goes where there is room (sim.place),
and two real blocks go onto one plate (the arm, rehearsed)."""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence

import numpy as np
import pybullet as p
import pytest

from sim import ObjectSpec, SceneConfig, World, create_body
from sim.place import (
    CONTENTS_MARGIN,
    SPOT_MARGIN,
    _spots,
    body_radius,
    leaves_room,
    room_left,
    top_points,
)
from sim.skills import Robot
from sim.support import check_support, contents, on_table, outline_radius, poses, supports

PLATE = ObjectSpec(1, "plate", "blue", "large", 0.35, 0.0, 0.0, (0.23, 0.23, 0.022))
BOWL = ObjectSpec(2, "bowl", "gray", "large", 0.30, -0.25, 0.0, (0.17, 0.17, 0.07))
BLOCKS = [
    ObjectSpec(3 + k, "block", "red", "small", 0.45, 0.1 + 0.06 * k, 0.0, (0.035, 0.035, 0.035))
    for k in range(3)
]
PLATE_TOP = 0.5 * 0.022 + 0.05 * 0.022  # sim.support.PLATE_TOP: the plate's collision top


@pytest.fixture
def world() -> Iterator[World]:
    """A world without the arm: a plate, a bowl and three small blocks, settled."""
    with World(SceneConfig(seed=0, objects=1), robot=False) as w:
        for body in w.bodies.values():
            p.removeBody(body, physicsClientId=w.client)
        w.specs = [PLATE, BOWL, *BLOCKS]
        w.bodies = {s.id: create_body(w.client, s) for s in w.specs}
        w.settle()
        yield w


def _put(world: World, object_id: int, xyz: tuple[float, float, float]) -> None:
    p.resetBasePositionAndOrientation(
        world.bodies[object_id], xyz, (0.0, 0.0, 0.0, 1.0), physicsClientId=world.client
    )
    world.settle(720)


def test_a_block_on_a_stack_on_a_plate_rests_on_the_plate(world: World) -> None:
    before = poses(world)
    side = BLOCKS[0].dims[2]
    for k, block in enumerate(BLOCKS):
        _put(world, block.id, (PLATE.x, PLATE.y, PLATE_TOP + (k + 0.5) * side + 0.001))
    # The top block is carried by the middle one, that by the bottom one, that by the plate.
    verdict = check_support(world, BLOCKS[2].id, PLATE.id, before)
    assert verdict.ok, verdict.reason
    assert str(PLATE.id) not in verdict.carried
    assert sorted(contents(world, PLATE.id)) == [b.id for b in BLOCKS]
    assert sorted(supports(world, BLOCKS[2].id)) == [PLATE.id, BLOCKS[0].id, BLOCKS[1].id]
    assert on_table(world, PLATE.id) and not on_table(world, BLOCKS[0].id)


def test_a_block_beside_the_plate_is_not_its_content(world: World) -> None:
    _put(world, BLOCKS[0].id, (PLATE.x, PLATE.y + 0.2, 0.5 * BLOCKS[0].dims[2]))
    assert contents(world, PLATE.id) == []
    assert supports(world, BLOCKS[0].id) == []


@pytest.mark.parametrize("target", [PLATE, BOWL], ids=["plate", "bowl"])
def test_the_next_object_hovers_clear_of_what_the_target_holds(
    world: World, target: ObjectSpec
) -> None:
    held = BLOCKS[1]
    empty = _spots(world, held, target)
    assert np.allclose(empty[0], (target.x, target.y), atol=0.005)  # empty: its centre first
    z = PLATE_TOP + 0.02 if target is PLATE else 0.03
    _put(world, BLOCKS[0].id, (target.x, target.y, z))
    assert contents(world, target.id) == [BLOCKS[0].id]
    first = _spots(world, held, target)[0]
    there = np.asarray(world.object_position(BLOCKS[0].id))[:2]
    room = float(np.linalg.norm(first - there)) - 2 * outline_radius(held)
    if target is PLATE:  # a plate has room beside the block: the spot keeps the margin
        assert room >= CONTENTS_MARGIN
    else:  # a bowl has less: the spot farthest from the block, at the opening's edge
        assert float(np.linalg.norm(first - (target.x, target.y))) > 0.02
        assert room > -outline_radius(held)


@pytest.mark.slow
def test_two_blocks_go_onto_one_plate_side_by_side_and_both_stay_there() -> None:
    # Seed 7 (8 objects): the pink and the orange block (1, 6) onto the blue plate (3).
    members, target = (1, 6), 3
    with World(SceneConfig(seed=7, objects=8)) as world:
        robot = Robot(world)
        before = poses(world)
        others = [i for i in world.bodies if i not in (*members, target)]
        for member in members:
            assert robot.pick(member).ok
            placed = robot.place(target)
            assert placed.ok and not placed.knocked, placed.reason
        robot.close()
        for member in members:
            verdict = check_support(world, member, target, before)
            assert verdict.ok, verdict.reason
            assert supports(world, member) == [target]  # on the plate, not on the other block
        for i in others:
            moved = np.linalg.norm(np.asarray(world.object_position(i)) - before[i].position)
            assert moved < 0.02, world.spec(i)


AT_ORIGIN = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))  # a top's pose: centred, unturned


def test_the_first_of_a_set_is_set_down_where_it_leaves_room_for_the_next(world: World) -> None:
    plate, block = PLATE, BLOCKS[0]
    spots = _spots(world, block, plate, after=[BLOCKS[1]])
    assert leaves_room(spots[0], world.object_pose(plate.id), block, plate, BLOCKS[1])
    # A bottle needs its neighbour's fingers beside it: on the centre of a 15.7 cm plate it
    # leaves no room for a second bottle, off the centre it does.
    small = ObjectSpec(9, "plate", "orange", "small", 0.4, 0.0, 0.0, (0.157, 0.157, 0.016))
    bottle = ObjectSpec(10, "bottle", "gray", "medium", 0.3, 0.2, 0.0, (0.054, 0.054, 0.163))
    assert not leaves_room(np.zeros(2), AT_ORIGIN, bottle, small, bottle)
    assert leaves_room(np.array([0.04, 0.0]), AT_ORIGIN, bottle, small, bottle)


def test_a_box_top_offers_its_rectangle_not_its_inscribed_circle() -> None:
    # Two 5.4 cm bottles on a 15 x 9.9 cm box: across its narrow side there is no room for both,
    # along its long side there is; the spots lie in the rectangle, turned as the box stands.
    box = ObjectSpec(9, "box", "black", "large", 0.0, 0.0, 0.0, (0.15, 0.099, 0.08))
    bottle = ObjectSpec(10, "bottle", "red", "small", 0.3, 0.2, 0.0, (0.054, 0.054, 0.16))
    turned = (np.zeros(3), np.array(p.getQuaternionFromEuler((0.0, 0.0, math.pi / 2))))
    for pose in (AT_ORIGIN, turned):
        points = top_points(box, pose, outline_radius(bottle) + SPOT_MARGIN)
        R = np.array(p.getMatrixFromQuaternion(pose[1].tolist())).reshape(3, 3)[:2, :2]
        local = [R.T @ q for q in points]  # in the box's own frame
        reach_x = max(abs(v[0]) for v in local)
        assert reach_x == pytest.approx(0.075 - 0.027 - SPOT_MARGIN, abs=1e-6)
        assert max(abs(v[1]) for v in local) < 0.0495 - 0.027
        best = max(points, key=lambda q: room_left(q, pose, bottle, box, bottle))
        assert leaves_room(best, pose, bottle, box, bottle)
    assert not leaves_room(np.zeros(2), AT_ORIGIN, bottle, box, bottle)


@pytest.mark.slow
def test_two_bottles_go_onto_a_narrow_box_one_after_the_other_along_its_long_side() -> None:
    # Seed 30 (8 objects): bottles 6 and 5 (5.4, 5.3 cm) onto the black box 1 (9.9 cm wide).
    # Spots in the box's inscribed circle left the second hanging over the edge in every
    # rehearsal; in its rectangle the first goes to one end and the second to the other.
    with World(SceneConfig(seed=30, objects=8)) as world:
        robot = Robot(world)
        members = sorted(
            (s.id for s in world.specs if s.category == "bottle"),
            key=lambda i: -world.spec(i).dims[0],
        )
        box = next(s.id for s in world.specs if s.category == "box" and s.color == "black")
        assert len(members) == 2 and min(world.spec(box).dims[:2]) < 0.1
        _place_one_after_another(world, robot, members, box)


def test_two_bottles_go_onto_one_plate_one_after_the_other() -> None:
    # Seed 5 (8 objects): gray bottles 4 and 3 and the orange plate 2 (15.7 cm). With bottle 4
    # set down at the plate's centre, bottle 3 fell in every rehearsal; told that 3 follows,
    # the arm sets 4 down off the centre, far side first, and both stand on the plate.
    with World(SceneConfig(seed=5, objects=8)) as world:
        robot = Robot(world)
        assert world.spec(2).category == "plate"
        assert {world.spec(i).category for i in (3, 4)} == {"bottle"}
        before = poses(world)
        for k, held in enumerate((4, 3)):
            assert robot.pick(held).ok
            assert robot.place(2, after=[3] if k == 0 else []).ok
        assert all(check_support(world, i, 2, before).ok for i in (3, 4))


def test_beside_what_a_box_holds_the_next_may_hang_over_its_long_side() -> None:
    # Seed 32: two 6.5 / 6.3 cm cans on a 14.9 x 9.8 cm box. Wholly on its top, the first stands
    # 3 cm from the centre and the second cannot stand beside it; hanging over the box's end by
    # half its radius it can, though across the narrow side the box leaves no such slack.
    box = ObjectSpec(1, "box", "white", "large", 0.45, 0.0, 0.0, (0.149, 0.098, 0.08))
    first = ObjectSpec(2, "can", "orange", "medium", 0.3, -0.2, 0.0, (0.065, 0.065, 0.123))
    second = ObjectSpec(3, "can", "yellow", "medium", 0.3, 0.2, 0.0, (0.063, 0.063, 0.126))
    with World(SceneConfig(seed=0, objects=1), robot=False) as w:
        for body in w.bodies.values():
            p.removeBody(body, physicsClientId=w.client)
        w.specs = [box, first, second]
        w.bodies = {s.id: create_body(w.client, s) for s in w.specs}
        _put(w, first.id, (box.x + 0.03, box.y, 0.08 + 0.0615 + 0.001))  # at one end
        assert contents(w, box.id) == [first.id]
        spot = _spots(w, second, box)[0]
        there = np.asarray(w.object_position(first.id))[:2]
        gap = float(np.linalg.norm(spot - there)) - outline_radius(first) - outline_radius(second)
        assert gap >= CONTENTS_MARGIN
        assert abs(spot[0] - box.x) > 0.5 * box.dims[0] - outline_radius(second)  # over the end


def test_a_mug_stands_wholly_on_a_top_by_its_body_its_handle_may_reach_over() -> None:
    # Seed 36: an 8.6 cm mug, its handle reaching 3.3 cm out, on an 18.4 cm plate with a second
    # mug to follow: with its handle counted it fitted only at the centre, where it left no room
    # for the second; by its body it may stand off the centre.
    plate = ObjectSpec(9, "plate", "gray", "large", 0.0, 0.0, 0.0, (0.184, 0.184, 0.019))
    mug = ObjectSpec(10, "mug", "black", "large", 0.3, 0.2, 0.0, (0.086, 0.086, 0.109))
    assert body_radius(mug) == pytest.approx(0.043) and outline_radius(mug) > 0.075
    assert len(top_points(plate, AT_ORIGIN, outline_radius(mug) + SPOT_MARGIN)) == 1
    points = top_points(plate, AT_ORIGIN, body_radius(mug) + SPOT_MARGIN)
    assert max(float(np.linalg.norm(q)) for q in points) > 0.03
    small = ObjectSpec(11, "mug", "gray", "small", 0.3, 0.2, 0.0, (0.072, 0.072, 0.081))
    best = max(points, key=lambda q: room_left(q, AT_ORIGIN, mug, plate, small))
    assert room_left(best, AT_ORIGIN, mug, plate, small) > room_left(
        np.zeros(2), AT_ORIGIN, mug, plate, small
    )


@pytest.mark.slow
@pytest.mark.parametrize(
    ("seed", "members", "target"), [(32, (5, 4), 2), (36, (4, 8), 3)], ids=["cans", "mugs"]
)
def test_a_set_goes_onto_a_top_that_just_holds_it(
    seed: int, members: tuple[int, ...], target: int
) -> None:
    # Seed 32: the orange and the yellow can (6.5, 6.3 cm) onto the white box (14.9 x 9.8 cm);
    # seed 36: the black and the gray mug (8.6, 7.2 cm) onto the gray plate (18.4 cm), largest
    # first as dialog.sets puts them. The second fell in every rehearsal before the rules above.
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        assert {world.spec(i).category for i in members} == {"can" if seed == 32 else "mug"}
        _place_one_after_another(world, robot, members, target)


def _place_one_after_another(
    world: World, robot: Robot, members: Sequence[int], target: int
) -> None:
    """Each of `members` picked and placed on `target` in turn (the rest named as to follow),
    then every one of them on it by `check_support`."""
    before = poses(world)
    for k, held in enumerate(members):
        assert robot.pick(held).ok
        placed = robot.place(target, after=members[k + 1 :])
        assert placed.ok, placed.reason
    robot.close()
    for held in members:
        verdict = check_support(world, held, target, before)
        assert verdict.ok, verdict.reason
