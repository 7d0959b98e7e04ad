"""Typos read as the words they were meant to be (grounding/spelling.py), on the real networks
and a rendered scene."""

from __future__ import annotations

import pytest

from app.bridge.frames import render_seed
from grounding import Grounder
from grounding.build import Models, build_models
from grounding.spelling import adjacent, keyboard_distance


@pytest.mark.parametrize(
    ("typed", "meant", "cost"),
    [
        ("bkue", "blue", 0.5),  # a neighbouring key
        ("purrple", "purple", 0.5),  # a letter doubled
        ("teh", "the", 0.5),  # two letters swapped
        ("cpu", "cup", 0.5),
        ("purpel", "purple", 0.5),
        ("gren", "green", 0.75),  # a letter dropped
        ("blue", "blue", 0.0),
        ("cap", "cup", 1.0),  # a key that is no neighbour
    ],
)
def test_keyboard_distance_prices_what_people_mistype(typed: str, meant: str, cost: float) -> None:
    assert keyboard_distance(typed, meant) == pytest.approx(cost)


def test_neighbouring_keys() -> None:
    assert adjacent("k", "l") and adjacent("e", "r") and adjacent("b", "h")
    assert not adjacent("a", "u") and not adjacent("q", "p") and not adjacent("a", "a")
    assert keyboard_distance("elephant", "plate") > 1.5


@pytest.fixture(scope="module")
def models() -> Models:
    return build_models()


@pytest.fixture(scope="module")
def seed0(models: Models) -> tuple[Grounder, dict]:
    # pink plate; gray, white bottles; red, gray, black bowls; blue, purple, gray balls; red cup
    frame, record = render_seed(0, 10)
    grounder = Grounder(models)
    grounder.load(frame, [o["box"] for o in record["objects"]])
    return grounder, record


def _what(record: dict, box: tuple) -> tuple[str, str]:
    (obj,) = [o for o in record["objects"] if tuple(map(float, o["box"])) == tuple(box)]
    return obj["color"], obj["category"]


@pytest.mark.parametrize(
    ("query", "read_as", "meant"),
    [
        ("the bkue ball", {"bkue": "blue"}, ("blue", "ball")),
        ("the purrple ball", {"purrple": "purple"}, ("purple", "ball")),
        ("teh red cpu", {"teh": "the", "cpu": "cup"}, ("red", "cup")),
        ("the whitte bottle", {"whitte": "white"}, ("white", "bottle")),
        ("The grwy bowl.", {"grwy": "gray"}, ("gray", "bowl")),
    ],
)
def test_a_typo_is_read_as_the_word_the_scene_supports(
    seed0: tuple[Grounder, dict], query: str, read_as: dict, meant: tuple
) -> None:
    grounder, record = seed0
    result = grounder.query(query)
    assert result.read_as == read_as and not result.ambiguous
    assert result.target is not None and _what(record, result.target.box) == meant
    assert result.to_json()["read_as"] == read_as and result.query == query
    assert result.fit.score > 0.5


def test_proper_words_that_are_no_typos_still_name_nothing(seed0: tuple[Grounder, dict]) -> None:
    grounder, _ = seed0
    for query, missing in (("the elephant", "elephant"), ("the fork", "fork")):
        result = grounder.query(query)
        assert result.target is None and missing in result.fit.unsupported
        assert result.read_as == {}


def test_a_typo_of_something_absent_says_what_is_missing(seed0: tuple[Grounder, dict]) -> None:
    # No box in view: "purpel" is read as "purple", and the box is what is missing.
    result = seed0[0].query("the purpel box")
    assert result.read_as == {"purpel": "purple"}
    assert result.target is None and result.fit.unsupported == ["box"]


def test_two_equally_near_readings_of_different_objects_are_asked_about(models: Models) -> None:
    # Seed 1 has bowls and boxes: "bol" is a letter from "bowl" and a key from "box".
    frame, record = render_seed(1, 10)
    grounder = Grounder(models)
    grounder.load(frame, [o["box"] for o in record["objects"]])
    result = grounder.query("the bol")
    assert set(result.ambiguous["bol"]) == {"bowl", "box"}
    assert result.read_as["bol"] == result.ambiguous["bol"][0]
    assert result.fit.score <= 0.5  # shared between the readings: the dialogue says it is unsure
