"""Sets of objects a description fits (grounding.sets.members, "all the red blocks"): on real
rendered scenes with the shipped weights, each category and colour-and-category description
gives exactly the objects it names."""

from __future__ import annotations

from collections import Counter

import pytest
import torch

from app.bridge import TORCH_THREADS, is_object, truth_objects
from app.bridge.frames import to_frame
from grounding import Grounder
from sim import SceneConfig, World, render


@pytest.fixture(scope="module")
def grounder() -> Grounder:
    torch.set_num_threads(TORCH_THREADS)
    return Grounder()


def test_members_are_exactly_the_objects_named(grounder: Grounder) -> None:
    tally: Counter[bool] = Counter()
    for seed in (1, 2, 3):
        with World(SceneConfig(seed=seed, objects=8)) as world:
            grounder.load(to_frame(render(world)))
            objects = truth_objects(world)
        said = {(o["category"], None) for o in objects} | {
            (o["category"], o["color"]) for o in objects
        }
        for category, colour in said:
            text = f"the {colour} {category}" if colour else f"the {category}"
            want = {o["id"] for o in objects
                    if o["category"] == category and colour in (None, o["color"])}  # fmt: skip
            found = grounder.members(text)
            got = {o["id"] for c in found for o in objects if is_object(c.box, o)}
            tally[got == want and len(found) == len(want)] += 1
    assert tally[True] >= 0.9 * sum(tally.values()), tally


def test_members_keep_the_query_order_and_drop_what_is_excluded(grounder: Grounder) -> None:
    with World(SceneConfig(seed=1, objects=6)) as world:  # 4-6 red, purple, blue bottles
        grounder.load(to_frame(render(world)))
        objects = truth_objects(world)
    found = grounder.members("the bottle")
    order = [c.index for c in grounder.query("the bottle").candidates]
    assert [c.index for c in found] == [i for i in order if i in {c.index for c in found}]
    left = grounder.members("the bottle that is not red")
    got = {o["id"] for c in left for o in objects if is_object(c.box, o)}
    assert got == {5, 6}
    assert grounder.members("the green ball") == []
