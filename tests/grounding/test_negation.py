"""Negation and exclusion (grounding/negation.py): the parse, and answers on the real networks
and a rendered scene."""

from __future__ import annotations

import pytest
import torch

from app.bridge.frames import render_seed
from grounding import Grounder
from grounding.build import build_models
from grounding.negation import Negation, bears, parse_negation


@pytest.mark.parametrize(
    ("query", "negation"),
    [
        ("the bottle that is not yellow", Negation("the bottle", ("yellow",))),
        ("the ball that isn't grey", Negation("the ball", ("gray",))),
        ("the cup that isnt red", Negation("the cup", ("red",))),  # as typed in a hurry
        ("not the pink box, the other one", Negation("the box", ("pink",))),
        ("any box except the gray one", Negation("any box", ("gray",))),
        ("the box that is neither yellow nor white", Negation("the box", ("yellow", "white"))),
        ("the purple thing that is not a ball", Negation("the purple thing", (), ("ball",))),
        ("the non-red cup", Negation("the cup", ("red",))),
        ("a cup but not the blue one", Negation("a cup", ("blue",))),
        ("the mug other than the black one", Negation("the mug", ("black",))),
        ("any ball but the green one", Negation("any ball", ("green",))),
        (
            "The red one that's not a bottle or a bowl.",
            Negation("the red one", (), ("bottle", "bowl")),
        ),
    ],
)
def test_exclusions_are_parsed(query: str, negation: Negation) -> None:
    assert parse_negation(query) == negation


@pytest.mark.parametrize(
    "query",
    [
        "the cup not far from the bowl",  # a hedged relation
        "the mug not too far from the plate",
        "the cup on the left, not the right one",  # a contrast the networks learnt
        "the big bowl, not the small one",
        "the bowl up front, not the one at the back",
        "the red cup",
    ],
)
def test_sides_places_sizes_and_plain_queries_are_left_to_the_networks(query: str) -> None:
    assert parse_negation(query) is None


@pytest.fixture(scope="module")
def seed0() -> tuple[Grounder, dict]:
    # pink plate; gray, white bottles; red, gray, black bowls; blue, purple, gray balls; red cup
    frame, record = render_seed(0, 10)
    grounder = Grounder(build_models())
    grounder.load(frame, [o["box"] for o in record["objects"]])
    return grounder, record


def _what(record: dict, box: tuple) -> tuple[str, str]:
    (obj,) = [o for o in record["objects"] if tuple(map(float, o["box"])) == tuple(box)]
    return obj["color"], obj["category"]


@pytest.mark.parametrize(
    ("query", "allowed"),
    [
        ("the bowl that is neither red nor black", {("gray", "bowl")}),
        ("any bowl except the gray one", {("red", "bowl"), ("black", "bowl")}),
        ("not the white bottle, the other one", {("gray", "bottle")}),
        ("the bottle other than the gray one", {("white", "bottle")}),
        ("the ball that isn't blue", {("purple", "ball"), ("gray", "ball")}),
        ("any ball but the purple one and the gray one", {("blue", "ball")}),
        ("the gray one that is neither a ball nor a bowl", {("gray", "bottle")}),
    ],
)
def test_the_answer_is_among_what_the_words_leave(
    seed0: tuple[Grounder, dict], query: str, allowed: set
) -> None:
    grounder, record = seed0
    result = grounder.query(query)
    assert result.target is not None and _what(record, result.target.box) in allowed
    assert result.fit.ok and 0.0 < result.fit.score <= 1.0


def test_an_exclusion_that_leaves_nothing_is_no_answer(seed0: tuple[Grounder, dict]) -> None:
    result = seed0[0].query("the non-red cup")  # the one cup is red
    assert result.target is None and not result.fit.ok and result.fit.score == 0.0


def test_a_colour_about_as_likely_as_another_is_borne_when_it_is_the_likeliest() -> None:
    # The next words' evidence of seed 1's dark red bottle with the shipped weights: red 1.17,
    # gray 1.15, purple 0.29 nats over the prior. Of the two colours it looks most like, red is
    # half and a bit: "the bottle that is not red" is not it. A blue one only seconded by red
    # bears red as little as its evidence says.
    vocab = build_models().vocab
    evidence = torch.full((2, 1, len(vocab)), -3.0)
    for region, words in enumerate(({"red": 1.17, "gray": 1.15, "purple": 0.29},
                                     {"blue": 2.5, "red": 0.5, "gray": 0.4})):  # fmt: skip
        for word, value in words.items():
            evidence[region, 0, vocab.word_id(word)] = value
    p = bears(torch.zeros(len(vocab)), vocab, evidence, Negation("the bottle", ("red",)))
    assert p[0] > 0.5 and p[1] < 0.15
