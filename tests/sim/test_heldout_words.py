"""The held-out generator's typo and negation families (sim/dataset/heldout_words.py)."""

from __future__ import annotations

import random

import pytest

from sim.camera import render, scene_record
from sim.dataset.geometry import Obj, with_view
from sim.dataset.heldout_words import NEIGHBOURS, mistype, negation_phrase, typo_phrase
from sim.dataset.meaning import resolve
from sim.scene import SceneConfig
from sim.world import World

WORDS = ("blue", "purple", "bottle", "cup", "box", "gray", "orange", "block")


def _objects(seed: int) -> list[Obj]:
    with World(SceneConfig(seed=seed, objects=12), robot=False) as world:
        frame = render(world)
        return with_view(scene_record(world, frame)["objects"], frame.K, frame.T_world_from_camera)


@pytest.fixture(scope="module")
def scenes() -> list[list[Obj]]:
    return [_objects(seed) for seed in range(4)]


def _one_typo(typed: str, word: str) -> bool:
    if len(typed) == len(word) + 1:  # doubled
        return any(typed[:i] + typed[i + 1 :] == word and typed[i] == typed[i - 1]
                   for i in range(1, len(typed)))  # fmt: skip
    if len(typed) == len(word) - 1:  # dropped
        return any(word[:i] + word[i + 1 :] == typed for i in range(len(word)))
    diff = [i for i in range(len(word)) if typed[i] != word[i]]
    if len(diff) == 1:  # a neighbouring key
        return typed[diff[0]] in NEIGHBOURS[word[diff[0]]]
    return len(diff) == 2 and diff[1] == diff[0] + 1 and typed[diff[0]] == word[diff[1]]


def test_a_typo_is_one_slip_of_the_kinds_people_make() -> None:
    rng = random.Random(0)
    for word in WORDS:
        for _ in range(30):
            typed = mistype(word, rng)
            assert typed is not None and typed != word and _one_typo(typed, word), (word, typed)
            assert len(word) >= 4 or len(typed) >= len(word)  # short words lose no letter


def test_neighbours_are_symmetric_and_near() -> None:
    assert "l" in NEIGHBOURS["k"] and "w" in NEIGHBOURS["e"] and "a" not in NEIGHBOURS["u"]
    assert all(a in NEIGHBOURS[b] for a, near in NEIGHBOURS.items() for b in near)


def test_typo_phrases_say_their_target_with_one_word_mistyped(scenes: list[list[Obj]]) -> None:
    made = 0
    for objects in scenes:
        for target in objects:
            found = typo_phrase(target, objects, random.Random(target["id"]))
            if found is None:
                continue
            text, meaning, reading = found
            assert resolve(meaning, objects) == [target["id"]]
            ((typed, meant),) = reading.items()
            assert typed in text.split() and meant in (target["color"], target["category"],
                                                       "grey", "glass")  # fmt: skip
            made += 1
    assert made > 10


def test_negations_exclude_every_other_object_of_the_kind(scenes: list[list[Obj]]) -> None:
    made = 0
    for objects in scenes:
        by_id = {o["id"]: o for o in objects}
        for target in objects:
            found = negation_phrase(target, objects, random.Random(target["id"]))
            if found is None:
                continue
            text, meaning, excluded = found
            assert resolve(meaning, objects) == [target["id"]] and target["id"] not in excluded
            others = [by_id[i] for i in excluded]
            same_kind = all(o["category"] == target["category"] for o in others)
            same_colour = all(o["color"] == target["color"] for o in others)
            assert same_kind or same_colour, text
            if same_kind:  # the colours it names are the others', never the target's
                assert target["color"] not in {o["color"] for o in others}
            made += 1
    assert made > 10
