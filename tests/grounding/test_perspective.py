"""Perspective (grounding/perspective.py): the parse, and answers measured from the robot and
the person on the real networks and a rendered scene."""

from __future__ import annotations

import math

import numpy as np
import pytest

from app.bridge.frames import render_seed
from grounding import Grounder
from grounding.build import build_models
from grounding.perspective import PERSON, ROBOT, Perspective, by_distance, parse_perspective
from sim.layout import CAMERA_POSITION


@pytest.mark.parametrize(
    ("query", "view"),
    [
        ("the cup nearest the robot", Perspective("the cup", ROBOT, True)),
        ("the bowl that's closest to you", Perspective("the bowl", ROBOT, True)),
        ("the block right in front of you", Perspective("the block", ROBOT, True)),
        ("the ball by your hand", Perspective("the ball", ROBOT, True)),
        ("the mug within your reach", Perspective("the mug", ROBOT, True)),
        ("the can closest to the robot's arm", Perspective("the can", ROBOT, True)),
        ("in front of you, the red cup", Perspective("the red cup", ROBOT, True)),
        ("the plate farthest from the robot", Perspective("the plate", ROBOT, False)),
        ("the mug out of your reach", Perspective("the mug", ROBOT, False)),
        ("the can farthest away from me", Perspective("the can", PERSON, False)),
        ("the block right by me", Perspective("the block", PERSON, True)),
        ("the box nearest my side of the table", Perspective("the box", PERSON, True)),
        ("the cup as close as possible to you", Perspective("the cup", ROBOT, True)),
    ],
)
def test_measures_from_the_robot_and_the_person_are_parsed(query: str, view: Perspective) -> None:
    assert parse_perspective(query) == view


@pytest.mark.parametrize(
    "query",
    [
        "the cup on your left",  # the robot's side: the networks learnt it
        "the cup to the left of you",
        "the ball by your left hand",
        "the cup by my right hand",
        "robot, pick up the cup",  # an address, not a measure
        "the bottle closer to me than the blue bottle",  # a comparison with a thing
        "the cup next to the bowl",
        "the cup in front of the bowl",
        "the red cup",
    ],
)
def test_sides_addresses_and_plain_queries_are_left_to_the_networks(query: str) -> None:
    assert parse_perspective(query) is None


def test_the_named_candidates_go_nearest_first_and_a_tie_halves_how_sure() -> None:
    key = np.array([-3.0, -3.5, -20.0])  # two cups and, far behind, something else
    new, sure = by_distance(key, np.array([0.40, 0.30, 0.10]), nearest=True)
    assert list(np.argsort(-new)) == [1, 0, 2] and sure == 1.0
    new, sure = by_distance(key, np.array([0.40, 0.30, 0.10]), nearest=False)
    assert list(np.argsort(-new)) == [0, 1, 2]
    _, sure = by_distance(key, np.array([0.30, 0.31, 0.10]), nearest=True)
    assert sure == 0.5
    same, sure = by_distance(key, np.full(3, np.nan), nearest=True)  # no depth: as it was
    assert np.array_equal(same, key) and sure == 1.0


@pytest.fixture(scope="module")
def seed0() -> tuple[Grounder, dict]:
    frame, record = render_seed(0, 10)
    grounder = Grounder(build_models())
    grounder.load(frame, [o["box"] for o in record["objects"]])
    return grounder, record


def _distance(obj: dict, at: tuple[float, float]) -> float:
    return math.hypot(obj["position"][0] - at[0], obj["position"][1] - at[1])


@pytest.mark.parametrize(
    ("query", "at", "nearest"),
    [
        ("the ball nearest the robot", (0.0, 0.0), True),  # three balls, two bottles on seed 0
        ("the bottle furthest away from you", (0.0, 0.0), False),
        ("the ball right by me", CAMERA_POSITION[:2], True),
        ("the ball most distant from me", CAMERA_POSITION[:2], False),
    ],
)
def test_the_answer_is_the_one_of_its_kind_nearest_or_farthest(
    seed0: tuple[Grounder, dict], query: str, at: tuple[float, float], nearest: bool
) -> None:
    grounder, record = seed0
    kind = [o for o in record["objects"] if o["category"] == query.split()[1]]
    ranked = sorted(kind, key=lambda o: _distance(o, at), reverse=not nearest)
    assert abs(_distance(ranked[0], at) - _distance(ranked[1], at)) > 0.04  # a clear one
    result = grounder.query(query)
    assert result.target is not None and result.fit.ok
    assert result.target.box == tuple(float(v) for v in ranked[0]["box"])
