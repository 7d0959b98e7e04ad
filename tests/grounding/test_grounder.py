"""The Grounder on a real rendered scene with the shipped weights: load once, query often."""

from __future__ import annotations

import numpy as np
import pytest

from app.bench_grounding import (
    LOAD_FLOOR_MS,
    QUERY_FLOOR_MS,
    QUERY_GROWTH,
    bench_latency,
    format_rows,
)
from app.frames import render_seed
from grounding.boxes import box_iou
from grounding.build import Models, build_models
from grounding.errors import GroundingError
from grounding.evaluate import choose_floors
from grounding.grounder import Grounder, NothingFits, combine_pairs, pair_posterior

# Scene 81 with 6 objects: a blue cup, a black mug, a gray mug, a red cup, a red bowl and a
# green block, so "the red cup" has a look-alike in colour and one in category.
SEED, OBJECTS = 81, 6


@pytest.fixture(scope="module")
def models() -> Models:
    return build_models()


@pytest.fixture(scope="module")
def scene() -> tuple:
    return render_seed(SEED, OBJECTS)


@pytest.fixture(scope="module")
def grounder(models: Models, scene: tuple) -> Grounder:
    g = Grounder(models)
    g.load(scene[0])
    return g


def _box_of(record: dict, color: str, category: str) -> np.ndarray:
    (obj,) = [o for o in record["objects"] if (o["color"], o["category"]) == (color, category)]
    return np.asarray(obj["box"], dtype=float)


def test_noisy_or_and_max_combine_pair_posteriors() -> None:
    lp = np.log(np.array([[0.5, 0.5], [0.9, 0.1]]))
    post = pair_posterior(lp, 1)
    np.testing.assert_allclose(post, [[0.25, 0.25], [0.45, 0.05]])
    keys, probs = combine_pairs(lp, 1, "noisy-or")
    np.testing.assert_allclose(probs, [1 - 0.75**2, 1 - 0.55 * 0.95])
    assert keys[1] > keys[0]
    keys, probs = combine_pairs(lp, 1, "max")
    np.testing.assert_allclose(probs, [0.25, 0.45])
    assert keys[1] > keys[0]
    # Target 0 half-fits two contexts, target 1 fits one well: per word the two are alike, so
    # a one-word query adds up target 0's contexts; over a ten-word sentence target 1's pair
    # is e^2 times likelier than each of target 0's, and noisy-or follows the sentence.
    lp = np.array([[-1.0, -1.0], [-0.8, -5.0]])
    assert np.argmax(combine_pairs(lp, 1, "noisy-or")[0]) == 0
    assert np.argmax(combine_pairs(lp, 10, "noisy-or")[0]) == 1
    # Pairs that do not exist (-inf) get no posterior; near-certain targets still rank apart.
    lp = np.array([[-np.inf, -0.1], [-0.2, -np.inf]])
    np.testing.assert_allclose(pair_posterior(lp, 3).sum(), 1.0)
    assert pair_posterior(lp, 3)[0, 0] == 0.0
    keys, _ = combine_pairs(np.array([[-1e-9, -1e-9], [-1e-7, -1e-7]]), 1, "noisy-or")
    assert keys[0] > keys[1]


def test_query_before_load_names_load(models: Models) -> None:
    with pytest.raises(GroundingError, match=r"load"):
        Grounder(models).query("the red cup")


def test_unique_red_cup_is_found(grounder: Grounder, scene: tuple) -> None:
    result = grounder.query("the red cup")
    assert result.target is not None
    assert box_iou(np.asarray(result.target.box), _box_of(scene[1], "red", "cup"))[0, 0] > 0.5
    assert result.target is result.candidates[0] and result.target.relevant


def test_purple_elephant_fits_nothing(grounder: Grounder) -> None:
    result = grounder.query("the purple elephant")
    assert result.target is None
    assert len(result.candidates) == len(grounder.scene.boxes)


def test_a_relation_passes_both_its_object_and_its_landmark_to_stage_2(
    grounder: Grounder, scene: tuple
) -> None:
    # The whole query's loss favours the landmark's longer phrase; the clusters of its
    # phrases ("cup", "red bowl") keep the cups as well as the bowl.
    analysis = grounder.analyse("the cup in front of the red bowl")
    kept = grounder.scene.boxes[analysis.relevant]
    for color, category in (("red", "bowl"), ("red", "cup"), ("blue", "cup")):
        assert box_iou(kept, _box_of(scene[1], color, category)).max() > 0.5, (color, category)


def test_a_query_without_caption_words_compares_every_object(
    grounder: Grounder, scene: tuple
) -> None:
    analysis = grounder.analyse("the object on the far left")
    assert analysis.generic and len(analysis.relevant) == len(grounder.scene.boxes)
    result = grounder.query("the object on the far left")
    leftmost = min(scene[1]["objects"], key=lambda o: o["box"][0] + o["box"][2])
    assert result.target is not None
    assert box_iou(np.asarray(result.target.box), np.asarray(leftmost["box"]))[0, 0] > 0.5


@pytest.mark.parametrize("absent", ["the blue bowl", "the green cup", "the red block"])
def test_a_colour_and_category_seen_only_apart_fit_nothing(grounder: Grounder, absent) -> None:
    # Scene 81 has a blue cup and a red bowl, green and red things, but none of these.
    analysis = grounder.analyse(absent)
    assert analysis.phrase_logprob < grounder.cfg.nothing_fits.min_phrase_logprob
    assert grounder.query(absent).target is None
    present = grounder.analyse("the red bowl")
    assert present.phrase_logprob > grounder.cfg.nothing_fits.min_phrase_logprob
    assert grounder.query("the red bowl").target is not None


def test_word_support_tells_words_no_object_bears(grounder: Grounder) -> None:
    # Scene 81 has nothing yellow and no ball: "yellow" is unlikely wherever a description
    # could say it, while "red" and "cup" are likely on the red cup.
    absent = grounder.analyse("the yellow cup").word_logprob
    present = grounder.analyse("the red cup").word_logprob
    assert present > -2.0 and absent < present - 4.0
    assert grounder.query("the yellow ball").target is None
    assert grounder.query("the red cup").target is not None


def test_every_proposal_is_ranked_relevant_first(grounder: Grounder) -> None:
    result = grounder.query("the cup left of the red bowl")
    boxes = sorted(tuple(c.box) for c in result.candidates)
    assert boxes == sorted(tuple(map(float, b)) for b in grounder.scene.boxes)
    flags = [c.relevant for c in result.candidates]
    assert flags == sorted(flags, reverse=True)
    assert set(result.to_json()) == {"query", "target", "candidates", "timing_ms"}
    assert set(result.to_json()["timing_ms"]) == {"load", "query"}


def test_exclude_moves_to_next_candidate(grounder: Grounder) -> None:
    first = grounder.query("the cup")
    assert first.target is not None
    second = grounder.query("the cup", exclude=[first.target.box])
    assert second.target is not None and second.target.box != first.target.box
    assert second.candidates[-1].box == first.target.box
    assert not second.candidates[-1].relevant
    again = grounder.query("the cup")
    assert again.target is not None and again.target.box == first.target.box


def test_gt_boxes_become_the_candidates(models: Models, scene: tuple) -> None:
    boxes = [o["box"] for o in scene[1]["objects"]]
    g = Grounder(models)
    g.load(scene[0], boxes)
    result = g.query("the red bowl")
    assert sorted(c.box for c in result.candidates) == sorted(tuple(b) for b in boxes)
    assert result.target is not None and result.target.box == tuple(
        _box_of(scene[1], "red", "bowl")
    )


@pytest.mark.parametrize("bad", ["", "   ", "word " * 201, "?!"])
def test_bad_queries_are_refused(grounder: Grounder, bad: str) -> None:
    with pytest.raises(GroundingError, match="query"):
        grounder.query(bad)


def test_unknown_words_get_an_answer(grounder: Grounder) -> None:
    result = grounder.query("xyzzy plugh")
    assert len(result.candidates) == len(grounder.scene.boxes)


@pytest.mark.slow
def test_latency_floors(models: Models) -> None:
    # Other jobs on a shared machine only ever add time: judge the best of three runs.
    runs = [bench_latency(counts=(10, 30), models=models) for _ in range(3)]
    for rows in runs:
        print("\n" + format_rows(rows))
    at10 = min((rows[0] for rows in runs), key=lambda r: r.query_ms)
    at30 = min((rows[1] for rows in runs), key=lambda r: r.query_ms)
    assert at10.load_ms <= LOAD_FLOOR_MS
    assert at10.query_ms <= QUERY_FLOOR_MS
    assert at30.query_ms <= QUERY_GROWTH * at10.query_ms


def test_floors_null_most_absent_within_the_budget() -> None:
    rng = np.random.default_rng(0)
    # Correct groundings: low loss, likely pairs; absent expressions: worse on every score.
    pos = np.column_stack([rng.normal(1, 0.3, 400), rng.normal(-1, 0.3, 400),
                           rng.normal(-2, 0.5, 400), rng.normal(-1, 0.5, 400),
                           rng.normal(-1, 0.5, 400)])  # fmt: skip
    neg = np.column_stack([rng.normal(3, 0.5, 100), rng.normal(-3, 0.5, 100),
                           rng.normal(-6, 1, 100), rng.normal(-5, 1, 100),
                           rng.normal(-5, 1, 100)])  # fmt: skip
    found = choose_floors(pos, neg, budget=0.01)
    assert found.lost <= 0.01 and found.caught > 0.9
    assert NothingFits.open().fits(*neg[0]) and not found.floors.fits(*neg[np.argmax(neg[:, 0])])
    # Fewer features: the floors past them stay off.
    two = choose_floors(pos[:, :2], neg[:, :2], budget=0.01)
    assert two.floors.min_token_logprob == -np.inf and two.caught > 0.5
