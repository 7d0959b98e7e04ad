"""sim.dataset.heldout: the held-out phrasings say what their meanings say, in every family, name
nothing when they are meant to, and stay out of training."""

from __future__ import annotations

import math
import random
import subprocess
import sys
from dataclasses import replace

import pytest

from sim.camera import render, scene_record
from sim.dataset import expressions as training
from sim.dataset.expressions import render as training_render
from sim.dataset.expressions import tokenize
from sim.dataset.geometry import EXTREMES, RELATIONS, Obj, with_view
from sim.dataset.heldout import (
    ABSENT_KINDS,
    FAMILIES,
    HEADS,
    ISH,
    ORDINAL_FORMS,
    POLITE,
    POLITE_AROUND,
    RELATION_LINKS,
    RELATION_WORDS,
    ROBOT_FORMS,
    SPEAKER_FORMS,
    Phrase,
    asr_form,
    reword,
)
from sim.dataset.heldout_scene import absent_phrases, extra_meanings, scene_phrases
from sim.dataset.heldout_words import PERSPECTIVE_MARGIN_M
from sim.dataset.meaning import SIDES, Meaning, resolve
from sim.objects import CATEGORIES, COLORS
from sim.scene import SceneConfig
from sim.world import World

SEEDS = range(6)  # six rendered scenes of 12 objects: every family occurs among them


def _objects(seed: int) -> list[Obj]:
    with World(SceneConfig(seed=seed, objects=12), robot=False) as world:
        frame = render(world)
        objects = scene_record(world, frame)["objects"]
        return with_view(objects, frame.K, frame.T_world_from_camera)


@pytest.fixture(scope="module")
def scenes() -> list[list[Obj]]:
    return [_objects(seed) for seed in SEEDS]


def _meanings(target: Obj, objects: list[Obj]) -> list[Meaning]:
    """Unique meanings of the kinds a data set's split holds (appearance, a relation, an image
    extreme, the robot's side), as the training generator would choose them."""
    looks = [Meaning(category=target["category"])]
    looks.append(Meaning(color=target["color"], category=target["category"]))
    landmarks = [
        Meaning(color=o["color"], category=o["category"]) for o in objects if o is not target
    ]
    kinds = [
        looks,
        [replace(a, relation=r, landmark=lm) for a in looks for r in RELATIONS for lm in landmarks],
        [replace(a, extreme=e) for a in looks for e in EXTREMES],
        [replace(a, robot_side=s) for a in looks for s in SIDES],
    ]
    unique = ([m for m in kind if resolve(m, objects) == [target["id"]]] for kind in kinds)
    return [found[0] for found in unique if found]


def _phrases(objects: list[Obj], seed: int) -> list[Phrase]:
    """Held-out sentences for every object with a few unique meanings of the split's kinds."""
    meanings = {o["id"]: _meanings(o, objects) for o in objects}
    return scene_phrases(objects, {i: m for i, m in meanings.items() if m}, random.Random(seed))


@pytest.fixture(scope="module")
def phrased(scenes: list[list[Obj]]) -> list[tuple[list[Obj], list[Phrase]]]:
    return [(objects, _phrases(objects, seed)) for seed, objects in zip(SEEDS, scenes, strict=True)]


def test_every_sentence_resolves_to_its_target_by_its_meaning(phrased) -> None:
    said = 0
    for objects, phrases in phrased:
        for p in phrases:
            if p.family == "perspective":  # where it stands is measured, not a Meaning (below)
                assert p.meaning.category == objects_by_id(objects)[p.target_id]["category"]
                continue
            expected = [] if p.target_id is None else [p.target_id]
            assert resolve(p.meaning, objects) == expected, p
            said += p.target_id is not None
    assert said > 100


def objects_by_id(objects: list[Obj]) -> dict[int, Obj]:
    return {o["id"]: o for o in objects}


def test_a_perspective_target_is_the_nearest_or_farthest_of_its_kind_from_the_robot(
    phrased,
) -> None:
    seen = 0
    for objects, phrases in phrased:
        for p in (p for p in phrases if p.family == "perspective"):
            target = objects_by_id(objects)[p.target_id]
            kind = [o for o in objects if o["category"] == target["category"]]
            r = sorted(math.hypot(*o["position"][:2]) for o in kind)
            mine = math.hypot(*target["position"][:2])
            far = any(w in p.text for w in ("farthest", "furthest", "distant"))
            assert mine == (r[-1] if far else r[0]), p  # no eye given: the robot's measures
            assert (r[-1] - r[-2] if far else r[1] - r[0]) >= PERSPECTIVE_MARGIN_M, p
            seen += 1
    assert seen >= 5


def test_every_family_and_absent_kind_occurs(phrased) -> None:
    families = {p.family for _, phrases in phrased for p in phrases}
    assert families == set(FAMILIES) | set(ABSENT_KINDS)


def test_absent_kinds_are_really_absent(phrased) -> None:
    for objects, phrases in phrased:
        present = {o["category"] for o in objects}
        for p in (p for p in phrases if p.target_id is None):
            m = p.meaning
            if p.family == "absent-category":
                assert m.category not in present and m.landmark is None
            elif p.family == "absent-colour":
                assert m.category in present and m.color is not None and m.landmark is None
                assert resolve(m, objects) == []
            else:
                assert p.family == "absent-landmark" and m.landmark is not None
                target = Meaning(category=m.category, color=m.color)
                assert resolve(target, objects) and not resolve(m.landmark, objects)


def test_extra_meanings_are_unique_and_of_the_new_kinds(scenes: list[list[Obj]]) -> None:
    kinds = set()
    for objects in scenes:
        for target in objects:
            for m in extra_meanings(target, objects, random.Random(target["id"])):
                assert resolve(m, objects) == [target["id"]]
                kinds.add(m.kind)
    assert kinds == {"relations", "between", "comparative", "speaker", "ordinal"}


def test_same_seed_same_sentences(scenes: list[list[Obj]]) -> None:
    assert _phrases(scenes[0], 7) == _phrases(scenes[0], 7)
    assert _phrases(scenes[0], 7) != _phrases(scenes[0], 8)


def test_lexicon_covers_every_category_and_colour() -> None:
    assert set(HEADS) == set(CATEGORIES)
    assert set(ISH) == set(COLORS)


def _obj(i: int, category: str, color: str, y: float = 0.0, u: float = 300.0) -> Obj:
    """A medium object standing at (0.4, y), its box 30 px wide around image x `u`."""
    return {
        "id": i, "category": category, "color": color, "size": "medium",
        "position": [0.4, y, 0.0], "dims": [0.08, 0.08, 0.1], "box": [u - 15, 200, u + 15, 260],
        "visible_fraction": 1.0, "u": u, "depth": 0.9,
    }  # fmt: skip


def test_seed_paper_phrasings_are_among_the_forms() -> None:
    objects = [_obj(1, "bottle", "blue", u=300.0), _obj(2, "cup", "green", u=400.0)]
    left_of_glass = Meaning(
        category="bottle", relation="left_of", landmark=Meaning(color="green", category="cup")
    )
    seen = set()
    for seed in range(300):
        rng = random.Random(seed)
        for m in (Meaning(color="blue", category="bottle"), left_of_glass):
            seen |= {t.lower().rstrip(".") for t, _ in reword(m, rng, objects)}
    paper = (
        "blue colored bottle", "a blue bottle on the table", "the blue bottle",
        "blue colored water bottle", "the water bottle left of the green glass",
    )  # fmt: skip
    assert set(paper) <= seen


def test_asr_form_is_lower_case_without_punctuation_and_numbers_in_words() -> None:
    assert asr_form("From the left, the 4th Cup.") == "from the left the fourth cup"
    assert (
        asr_form("The bigger of the 2 red-coloured cups?")
        == "the bigger of the two red coloured cups"
    )


def test_absent_expressions_need_something_to_lack() -> None:
    pairs = [(c, k) for c in CATEGORIES for k in COLORS]
    objects = [_obj(i, c, k, u=10.0 * i) for i, (c, k) in enumerate(pairs)]
    phrases = absent_phrases(objects, random.Random(0))
    assert {p.family for p in phrases} == {"absent-category", "absent-landmark"}
    assert all(p.meaning.category not in CATEGORIES or p.meaning.landmark for p in phrases)


def test_heldout_sentences_are_not_the_training_generators(phrased) -> None:
    """Apart from the plain control and the seed paper's own phrasings (which training must say
    too), a held-out sentence is hardly ever one the training generator makes of its meaning."""
    said: dict[Meaning, set[str]] = {}
    same = total = 0
    for _, phrases in phrased:
        for p in phrases:
            if p.target_id is None or p.family in ("appearance-plain", "seed-paper"):
                continue
            if p.meaning not in said:
                rng = random.Random(0)
                said[p.meaning] = {
                    " ".join(tokenize(training_render(p.meaning, rng))) for _ in range(100)
                }
            total += 1
            same += " ".join(tokenize(p.text)) in said[p.meaning]
    assert same <= 0.02 * total, f"{same} of {total} held-out sentences are training sentences"


def test_heldout_phrase_lists_share_nothing_with_the_training_generators() -> None:
    """The relation words, the words between noun and relation, the "between" forms, the
    ordinal and side forms and the requests are the held-out generator's own: none is one of
    training's."""
    for rel, words in RELATION_WORDS.items():
        assert not set(words) & set(training.RELATION_WORDS[rel]), rel
    links = {t.split("{r}")[0].replace("{np}", "").strip(" ,") for t in training.RELATION_TEMPLATES}
    assert not set(RELATION_LINKS) & links
    assert not set(ORDINAL_FORMS) & set(training.ORDINAL_TEMPLATES)
    assert not set(SPEAKER_FORMS) & set(training.SPEAKER_TEMPLATES)
    assert not set(ROBOT_FORMS) & set(training.ROBOT_TEMPLATES)
    for words in ("on one side", "flanked", "sandwiched", "halfway", "resting"):  # _between's
        assert not [t for t in training.BETWEEN_TEMPLATES if words in t], words
    openers = {o.strip() for o in training.OPENERS}
    assert not {f.split("{x}")[0].strip() for f in POLITE} & openers
    closers = {c.strip(" ,") for c in training.CLOSERS}
    assert not {f.split("{x}")[1].strip(" ,?") for f in POLITE_AROUND} & closers


def test_training_never_imports_the_heldout_generator() -> None:
    code = (
        "import sys\n"
        "import grounding.train, grounding.trainsets, sim.dataset.generate, sim.dataset.describe\n"
        "import sim.dataset, app.commands.train, app.commands.data\n"
        "assert 'sim.dataset.heldout' not in sys.modules, 'training imported the held-out set'\n"
        "assert 'app.bridge.heldout_eval' not in sys.modules\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
