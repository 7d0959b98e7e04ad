"""The Grounder on a real rendered scene with the shipped weights: load once, query often."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.bench.grounding import (
    LOAD_FLOOR_MS,
    QUERY_FLOOR_MS,
    QUERY_GROWTH,
    bench_latency,
    format_rows,
)
from app.bridge.frames import render_seed
from grounding.boxes import box_iou
from grounding.build import Models, build_models
from grounding.calibration import CalibrationSample, choose_floors, fit_logistic
from grounding.errors import GroundingError
from grounding.fit import Answer, NothingFits, Support
from grounding.grounder import Grounder
from grounding.ranking import combine_pairs, pair_posterior
from grounding.text import CATEGORY_NAMES, unknown_things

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
    assert result.target is None and not result.fit.ok and result.fit.score == 0.0
    assert "elephant" in result.fit.unsupported
    assert len(result.candidates) == len(grounder.scene.boxes)
    assert result.to_json()["fit"] == {
        "ok": False,
        "score": 0.0,
        "unsupported": result.fit.unsupported,
    }


@pytest.mark.parametrize(
    "query", ["the red cup", "the cup in front of the red bowl", "the purple elephant"]
)
def test_candidates_are_sorted_by_score_and_relevant_marks_the_cluster(
    grounder: Grounder, query: str
) -> None:
    """CONTRACT.md: candidates sorted by likelihood, best first; `relevant` marks those kept by
    relevancy clustering, whether or not anything fits."""
    result = grounder.query(query)
    scores = [c.score for c in result.candidates]
    assert all(a >= b for a, b in zip(scores, scores[1:], strict=False)), scores
    kept = [c for c in result.candidates if c.relevant]
    assert len(kept) == len(grounder.analyse(query).relevant) > 0
    assert kept == result.candidates[: len(kept)]
    assert sum(c.score for c in kept) == pytest.approx(1.0)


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
    floor = grounder.cfg.nothing_fits.min_phrase
    assert min(grounder.analyse(absent).support.phrase_gaps) < floor
    result = grounder.query(absent)
    assert result.target is None and set(result.fit.unsupported) & set(absent.split()[1:])
    assert min(grounder.analyse("the red bowl").support.phrase_gaps) > floor
    found = grounder.query("the red bowl")
    assert found.target is not None and found.fit.ok and not found.fit.unsupported


def test_word_evidence_tells_words_no_object_bears(grounder: Grounder) -> None:
    # Scene 81 has nothing yellow and no ball: the scene says "yellow" far less than regions
    # in general do, while "red" and "cup" are borne by the red cup.
    absent = dict(zip(*_evidence(grounder, "the yellow cup"), strict=True))
    present = dict(zip(*_evidence(grounder, "the red cup"), strict=True))
    assert min(present.values()) > absent["yellow"] + 3.0
    result = grounder.query("the yellow ball")
    assert result.target is None and {"yellow", "ball"} <= set(result.fit.unsupported)
    assert grounder.query("the red cup").target is not None


def test_a_category_is_judged_by_its_best_name(grounder: Grounder) -> None:
    # The captioner draws among a category's names at random, so their odds on one region are
    # noise: each name of the cups of scene 81 gets the evidence of the best of them.
    kin = grounder.models.captioner.word_kin
    vocab = grounder.models.vocab
    names = [vocab.word_id(w) for w in ("cup", "glass", "tumbler")]
    assert len({int(kin[i]) for i in names}) == 1
    assert int(kin[vocab.word_id("cup")]) != int(kin[vocab.word_id("mug")])
    assert int(kin[vocab.word_id("red")]) != int(kin[vocab.word_id("blue")])
    evidence = [dict(zip(*_evidence(grounder, f"the red {w}"), strict=True))[w] for w in
                ("cup", "glass", "tumbler")]  # fmt: skip
    assert max(evidence) - min(evidence) < 1e-6
    assert grounder.query("the red tumbler").target is not None


def _evidence(grounder: Grounder, text: str) -> tuple[tuple[str, ...], tuple[float, ...]]:
    support = grounder.analyse(text).support
    return support.evidence_words, support.evidence


@pytest.mark.parametrize(
    ("query", "missing"),
    [
        ("the cup next to the kettle", ["kettle"]),
        ("the toaster", ["toaster"]),
        ("please, thanks", ["please", "thanks"]),
        ("请把杯子拿起来", ["请把杯子拿起来"]),
    ],
)
def test_unknown_things_fillers_and_other_languages_fit_nothing(
    grounder: Grounder, query: str, missing: list[str]
) -> None:
    result = grounder.query(query)
    assert result.target is None and result.fit.unsupported == missing


@pytest.mark.parametrize(
    ("query", "things"),
    [
        ("that kettle right there", ["kettle"]),
        ("the candle painted green", ["candle"]),
        ("the blue item among the water bottles", []),
        ("the white one among the toy blocks", []),
        ("grab the leftmost cup in the picture", []),
        ("i'm looking for a green vase, can you help?", ["vase"]),
        ("the drink can you have on your right", []),
        ("the red glass left of the sponge", ["sponge"]),
        ("this tennis racket right here", ["tennis racket"]),
        ("the cup with water in it", []),
        ("a glass of milk", []),
        ("the cup made of plastic", []),
        ("the mug in front of kettle", ["kettle"]),
        ("that bowl, if you'd be so kind", []),
    ],
)
def test_an_unknown_thing_is_a_head_noun_not_a_modifier(
    models: Models, query: str, things: list[str]
) -> None:
    assert unknown_things(query, models.vocab) == things


def test_unfamiliar_wording_of_a_present_thing_still_fits(grounder: Grounder, scene: tuple) -> None:
    truth = _box_of(scene[1], "red", "cup")
    for text in ("that red cup there", "the cup in red", "a red colored cup please"):
        result = grounder.query(text)
        assert result.fit.ok and result.target is not None, text
        assert box_iou(np.asarray(result.target.box), truth)[0, 0] > 0.5, text


def test_plurals_are_caption_words_graded_sizes_are_not(models: Models) -> None:
    # "the left one of the two cups" names cups: stage 1 keeps the cups, not every object.
    captioner, vocab = models.captioner, models.vocab
    for plural, singular in (("cups", "cup"), ("boxes", "box"), ("glasses", "glass")):
        assert captioner.caption_tokens(vocab.encode(plural)) == vocab.encode(singular)
    # A graded size is relative: "the bigger bowl" may be a small one.
    for graded in ("bigger", "smallest", "larger"):
        assert captioner.caption_tokens(vocab.encode(graded)) == []


def test_a_request_is_not_taken_for_a_can(grounder: Grounder, scene: tuple) -> None:
    truth = _box_of(scene[1], "red", "cup")
    for text in ("can you find the red cup for me?", "could you please show me the red cup"):
        result = grounder.query(text)
        assert result.fit.ok and result.target is not None, text
        assert box_iou(np.asarray(result.target.box), truth)[0, 0] > 0.5, text
        assert "can" not in result.fit.unsupported


@pytest.mark.parametrize(
    ("query", "phrases"),
    [
        ("the cup that looks white", ["white cup"]),
        ("the plate of a green colour", ["green plate"]),
        ("the can painted black", ["black can"]),
        ("the mug beside the bluish-looking mug", ["mug", "blue mug"]),
        ("the green colored bottle", ["green bottle"]),
        ("the bowl next to the red one", ["bowl", "red"]),
        ("the cup left of the red bowl", ["cup", "red bowl"]),
        ("the cup that is bigger", ["cup"]),
        ("the little cup left of the big bowl", ["small cup", "large bowl"]),
    ],
)
def test_a_colour_said_after_its_noun_describes_that_thing(
    grounder: Grounder, query: str, phrases: list[str]
) -> None:
    vocab = grounder.models.vocab
    found = grounder.described_phrases(vocab.encode(query))
    assert [vocab.decode(p) for p in found] == phrases


def test_the_target_term_prefers_what_the_query_names_first(grounder: Grounder) -> None:
    # Stage 1's loss of each relevant proposal as the target: the cups fit "the cup in front
    # of the red bowl" better than its landmark, the red bowl, does.
    analysis = grounder.analyse("the cup in front of the red bowl")
    captions = [grounder.scene.captions[i] for i in analysis.relevant]
    losses = dict(zip(captions, analysis.target_losses, strict=True))

    def named(caption: str, category: str) -> bool:  # "red tumbler" is a cup too
        return any(name in caption for name in CATEGORY_NAMES[category])

    cups = [v for c, v in losses.items() if named(c, "cup")]
    bowls = [v for c, v in losses.items() if named(c, "bowl")]
    assert cups and bowls and max(cups) < min(bowls), losses


def test_every_proposal_is_ranked_relevant_first(grounder: Grounder) -> None:
    result = grounder.query("the cup left of the red bowl")
    boxes = sorted(tuple(c.box) for c in result.candidates)
    assert boxes == sorted(tuple(map(float, b)) for b in grounder.scene.boxes)
    flags = [c.relevant for c in result.candidates]
    assert flags == sorted(flags, reverse=True)
    assert set(result.to_json()) == {"query", "target", "candidates", "fit", "read_as", "timing_ms"}
    assert result.to_json()["read_as"] == {}
    assert set(result.to_json()["timing_ms"]) == {"load", "query"}


def test_candidates_carry_their_proposal_index(grounder: Grounder) -> None:
    result = grounder.query("the cup left of the red bowl")
    scene = grounder.scene
    assert sorted(c.index for c in result.candidates) == list(range(len(scene.boxes)))
    for c in result.candidates:
        assert c.box == tuple(map(float, scene.boxes[c.index]))
        assert c.extent == scene.proposals[c.index].extent
        assert "index" not in c.to_json() and "extent" not in c.to_json()


def test_ask_words_the_question_about_a_candidate(grounder: Grounder) -> None:
    target = grounder.query("the red cup").target
    assert target is not None
    question = grounder.ask(target.index)
    assert question.index == target.index and question.text.startswith("Do you mean the ")
    with pytest.raises(GroundingError, match="not a proposal"):
        grounder.ask(len(grounder.scene.boxes))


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


def test_unknown_words_get_a_ranking_and_no_answer(grounder: Grounder) -> None:
    result = grounder.query("xyzzy plugh")
    assert len(result.candidates) == len(grounder.scene.boxes)
    assert result.target is None and result.fit.unsupported == ["xyzzy", "plugh"]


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


def _samples(rng: np.random.Generator, n: int, ev: float, gap: float, right: bool) -> list:
    return [
        CalibrationSample(
            Support(
                ("w",),
                ("w",),
                (float(rng.normal(ev, 1.0)),),
                ("w",),
                (float(rng.normal(gap, 1.0)),),
            ),
            Answer(float(rng.uniform(0.5, 1.0)), float(rng.uniform(0.0, 2.0)), 1.0),
            right,
            not right,
        )  # fmt: skip
        for _ in range(n)
    ]


def test_floors_null_most_absent_within_the_budget() -> None:
    rng = np.random.default_rng(0)
    # Correct groundings: words well borne; absent expressions: lower on both scores.
    pos, neg = _samples(rng, 400, 0.0, -0.5, True), _samples(rng, 100, -6.0, -6.0, False)
    floors, lost, caught = choose_floors(pos, neg, budget=0.01)
    assert lost <= 0.01 and caught > 0.9
    assert not NothingFits.open().unsupported(neg[0].support)
    assert sum(bool(floors.unsupported(s.support)) for s in pos) <= 4
    # A floor keeps a margin on both sides: half-way between the highest absent score that it
    # alone catches and the lowest right one the grid allowed (here the lowest of all).
    only_evidence = _samples(rng, 100, -6.0, 0.0, False)
    floors, lost, _ = choose_floors(pos, only_evidence, budget=0.01)
    caught = [s.support.evidence[0] for s in only_evidence
              if s.support.evidence[0] < floors.min_evidence]  # fmt: skip
    assert lost == 0.0 and caught
    assert max(caught) < floors.min_evidence < min(s.support.evidence[0] for s in pos)
    # A negative with an unknown thing is always nulled, whatever its scores.
    unknown = replace(pos[0].support, unknown=("toaster",))
    assert floors.unsupported(unknown) == ["toaster"]


def _two_words(rng: np.random.Generator, n: int, noun: float, colour: float, right: bool) -> list:
    """Samples naming a colour and a category noun, each word with its own evidence."""
    return [
        CalibrationSample(
            Support(
                ("red", "mug"),
                ("red", "mug"),
                (float(rng.normal(colour, 0.5)), float(rng.normal(noun, 0.5))),
            ),
            Answer(0.9, 1.0, 1.0),
            right,
            not right,
        )
        for _ in range(n)
    ]


def test_a_floor_of_its_own_for_category_nouns_catches_near_kin() -> None:
    rng = np.random.default_rng(2)
    # Right answers: nouns well borne (0), colours weaker (-3); absent near kin ("the mug"
    # beside a glass): the noun at -2.5, above any colour of a right answer.
    pos = _two_words(rng, 400, 0.0, -3.0, True)
    neg = _two_words(rng, 100, -2.5, 0.0, False)
    floors, lost, caught = choose_floors(pos, neg, budget=0.01)
    assert lost <= 0.01 and caught > 0.9
    assert floors.min_noun > floors.min_evidence
    assert "mug" in floors.unsupported(neg[0].support)
    # The floor judges category nouns only: a colour as low passes.
    low_colour = replace(pos[0].support, evidence=(-2.5, 0.0))
    assert not floors.unsupported(low_colour)


def test_fit_score_is_a_calibrated_probability_of_a_right_answer() -> None:
    rng = np.random.default_rng(1)
    right, wrong = _samples(rng, 600, 0.0, -0.5, True), _samples(rng, 600, -2.0, -2.0, False)
    score = fit_logistic(right + wrong)
    probs = np.array([score(s.features()) for s in right + wrong])
    labels = np.array([s.right for s in right + wrong])
    assert probs[labels].mean() > 0.6 > 0.4 > probs[~labels].mean()
    # Calibrated: within each decile of score, about that share of the answers are right.
    bins = np.minimum((probs * 10).astype(int), 9)
    gaps = [abs(probs[bins == b].mean() - labels[bins == b].mean()) * (bins == b).mean()
            for b in range(10) if (bins == b).any()]  # fmt: skip
    assert sum(gaps) < 0.05
