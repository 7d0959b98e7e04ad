"""Support relations (grounding/resting.py): the parse, the geometry of one object lying in or on
another, and answers on the real networks and a rendered scene with objects set on others
(sim/dataset/stacked.py), with ground-truth boxes and with segmented proposals."""

from __future__ import annotations

import numpy as np
import pytest

from app.bridge.frames import to_frame
from grounding import Grounder, box_iou
from grounding.build import build_models
from grounding.perception import Proposal
from grounding.resting import Resting, parse_resting, resting_on
from sim.camera import CameraConfig, render, scene_record
from sim.dataset.stacked import stacked_world, with_support


@pytest.mark.parametrize(
    ("query", "rest"),
    [
        ("the cup in the bowl", Resting("the cup", "the bowl", True, "in the bowl")),
        ("the block on the plate", Resting("the block", "the plate", True, "on the plate")),
        ("the ball that is in a cup", Resting("the ball", "a cup", True, "in a cup")),
        ("the can on top of the box", Resting("the can", "the box", True, "on top of the box")),
        ("the block off the plate", Resting("the block", "the plate", True, "off the plate")),
        ("the thing on the green plate",
         Resting("the thing", "the green plate", True, "on the green plate")),
        ("the plate with the mug on it",
         Resting("the plate", "the mug", False, "with the mug on it")),
        ("the bowl holding the ball", Resting("the bowl", "the ball", False, "holding the ball")),
        ("the box under the red can",
         Resting("the box", "the red can", False, "under the red can")),
        ("the bowl that has a ball in it",
         Resting("the bowl", "a ball", False, "that has a ball in it")),
    ],
)  # fmt: skip
def test_what_lies_in_or_on_what_is_parsed(query: str, rest: Resting) -> None:
    assert parse_resting(query) == rest


@pytest.mark.parametrize(
    "query",
    [
        "the cup on the left of the bowl",  # a side, a place: the networks learnt them
        "the cup in front of the bowl",
        "the cup in the middle",
        "the cup on your left",
        "the red cup on the table",
        "the plate with the mug",  # "with" alone says nothing of lying on it
        "the plate with the mug on one side and the cup on the other",
        "the red cup",
    ],
)
def test_sides_places_and_other_relations_are_left_to_the_networks(query: str) -> None:
    assert parse_resting(query) is None


def _proposal(xy: tuple[float, float], extent: tuple[float, float, float], base: float) -> Proposal:
    return Proposal((0, 0, 1, 1), np.zeros((1, 1), bool), (*xy, 0.05), extent, 0.0, base)


def test_lying_on_needs_the_centre_over_the_footprint_and_a_raised_base_or_smaller_footprint() -> (
    None
):
    plate = _proposal((0.40, 0.0), (0.18, 0.18, 0.02), 0.0)
    on_plate = _proposal((0.42, 0.01), (0.06, 0.06, 0.10), 0.02)  # raised by the plate
    in_bowl = _proposal((0.40, 0.0), (0.06, 0.06, 0.08), 0.005)  # on the floor, but smaller
    beside = _proposal((0.55, 0.0), (0.06, 0.06, 0.10), 0.0)  # next to it, on the table
    held = resting_on([plate, on_plate, in_bowl, beside], [1, 2, 3, 0], [0])
    assert held[:, 0].tolist() == [True, True, False, False]  # and the plate on nothing
    assert not resting_on([on_plate, plate], [1], [0])[0, 0]  # the carrier is not on it


def test_what_is_raised_over_a_smaller_carrier_seen_only_in_part_lies_on_it() -> None:
    # A bowl on a can: the can's visible footprint is a sliver in front (the bowl hides its
    # top), so the bowl's centre is not over it, but the can's centre is under the bowl.
    can = _proposal((0.44, -0.14), (0.07, 0.03, 0.14), 0.01)
    bowl = _proposal((0.39, -0.155), (0.16, 0.14, 0.21), 0.14)
    bowl_beside = _proposal((0.39, -0.155), (0.16, 0.14, 0.06), 0.0)  # on the table
    assert resting_on([bowl, can], [0], [1])[0, 0]
    assert not resting_on([bowl_beside, can], [0], [1])[0, 0]
    assert not resting_on([bowl, can], [1], [0])[0, 0]  # the can is not on the bowl


def test_a_base_is_read_from_the_points_that_are_not_the_other_ones() -> None:
    # A box given for a bowl on a can holds the can's points below the bowl.
    mask = np.zeros((10, 10), bool)
    mask[:, :5] = True  # the bowl's box: the bowl (rows 0-4) and the can below it (rows 5-9)
    can_mask = np.zeros((10, 10), bool)
    can_mask[5:, :5] = True
    heights = np.where(np.arange(50) < 25, 0.15, 0.02).astype(np.float32)
    bowl = Proposal((0, 0, 5, 10), mask, (0.4, 0.0, 0.15), (0.16, 0.14, 0.2), 0.0, 0.02, heights)
    can = Proposal((0, 5, 5, 10), can_mask, (0.4, 0.0, 0.07), (0.07, 0.07, 0.14), 0.0, 0.01,
                   np.full(25, 0.02, np.float32))  # fmt: skip
    assert bowl.base_without(can) == pytest.approx(0.15)
    assert can.base_without(bowl) == pytest.approx(0.01)  # all its points are shared: its own base
    assert bowl.base_without(can, min_pixels=30) == pytest.approx(0.02)  # too few of its own


@pytest.fixture(scope="module")
def stacked() -> tuple[Grounder, object, dict, list[tuple[int, int]]]:
    # Seed 5015: a yellow block on a white box and a green cup on a blue can.
    world, made = stacked_world(5015, 8)
    with world:
        frame = render(world, CameraConfig())
        record = with_support(scene_record(world, frame), world)
    return Grounder(build_models()), to_frame(frame), record, made


def _box(record: dict, object_id: int) -> np.ndarray:
    (obj,) = [o for o in record["objects"] if o["id"] == object_id]
    return np.array([obj["box"]], float)


@pytest.mark.parametrize("proposals", ["gt", "segment"])
def test_the_answer_lies_on_the_landmark_and_a_carrier_is_found_by_what_it_carries(
    stacked: tuple, proposals: str
) -> None:
    grounder, frame, record, made = stacked
    assert len(made) == 2
    grounder.load(frame, [o["box"] for o in record["objects"]] if proposals == "gt" else None)
    names = {o["id"]: f"{o['color']} {o['category']}" for o in record["objects"]}
    for held, under in made:
        on = grounder.query(f"the {names[held].split()[1]} on the {names[under]}")
        assert on.target is not None and on.fit.ok
        assert on.fit.score == grounder.cfg.resting_score.answered  # RestingScore, not FitScore
        assert box_iou(np.array([on.target.box]), _box(record, held))[0, 0] > 0.5
        carrier = grounder.query(f"the thing with the {names[held]} on it")
        assert carrier.target is not None
        assert box_iou(np.array([carrier.target.box]), _box(record, under))[0, 0] > 0.5


@pytest.mark.parametrize(
    ("query", "missing"),
    [
        ("the thing on the green block", "on the green block"),  # seed 5015: nothing on it
        ("the block in the blue cup", "in the blue cup"),  # nothing in it
    ],
)
def test_nothing_in_or_on_the_landmark_is_nothing_fits_with_the_relation_missing(
    stacked: tuple, query: str, missing: str
) -> None:
    grounder, frame, record, _ = stacked
    grounder.load(frame, [o["box"] for o in record["objects"]])
    result = grounder.query(query)
    assert result.target is None and not result.fit.ok
    # As often as the first candidate still was the one meant on the stacked development set.
    assert result.fit.score == grounder.cfg.resting_score.lost < 0.2
    assert result.fit.unsupported == [missing]


@pytest.mark.parametrize("proposals", ["gt", "segment"])
def test_what_lies_in_a_container_is_not_what_the_container_carries(proposals: str) -> None:
    # Seed 5059: a gray can in a yellow bowl, nothing on the can. The bowl's crop shows the can,
    # so "the gray can" names the bowl too; the can itself is named better, and is no carrier.
    world, made = stacked_world(5059, 8)
    with world:
        frame = render(world, CameraConfig())
        record = with_support(scene_record(world, frame), world)
    names = {o["id"]: f"{o['color']} {o['category']}" for o in record["objects"]}
    (bowl_id,) = [b for a, b in made if (names[a], names[b]) == ("gray can", "yellow bowl")]
    grounder = Grounder(build_models())
    grounder.load(
        to_frame(frame), [o["box"] for o in record["objects"]] if proposals == "gt" else None
    )
    nothing = grounder.query("the thing on the gray can")
    assert nothing.target is None and nothing.fit.unsupported == ["on the gray can"]
    bowl = grounder.query("the bowl with the gray can in it")
    assert bowl.target is not None
    assert box_iou(np.array([bowl.target.box]), _box(record, bowl_id))[0, 0] > 0.5
