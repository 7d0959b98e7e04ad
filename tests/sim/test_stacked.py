"""Scenes with objects resting in and on others (sim/dataset/stacked.py) and the held-out support
sentences about them (sim/dataset/heldout_support.py)."""

from __future__ import annotations

import json
import random
from pathlib import Path

import numpy as np
import pytest

from sim import SimError
from sim.camera import render, scene_record
from sim.dataset import DatasetConfig, generate_dataset
from sim.dataset.geometry import with_view
from sim.dataset.heldout_support import SUPPORT_ABSENT, SUPPORT_FAMILIES, support_phrases
from sim.dataset.stacked import STACKS, stacked_world, with_support
from sim.scene import SceneConfig
from sim.support import contents, refusal, supports
from sim.world import World

SEEDS = range(5000, 5008)


def test_each_stack_lies_in_or_on_its_target_which_could_take_it_and_nothing_else_moved() -> None:
    made_any = 0
    for seed in SEEDS:
        with World(SceneConfig(seed=seed, objects=8)) as plain:
            before = {i: np.asarray(plain.object_position(i)) for i in plain.bodies}
        world, made = stacked_world(seed, 8)
        with world:
            assert len(made) <= 2
            moved = {a for a, _ in made}
            for held, under in made:
                assert supports(world, held) == [under]
                assert held in contents(world, under)
                assert refusal(world.spec(held), world.spec(under)) is None
            for i, pos in before.items():
                if i not in moved:
                    assert np.linalg.norm(np.asarray(world.object_position(i)) - pos) < 0.011
            record = with_support(scene_record(world, render(world)), world)
            resting = {o["id"]: o["rests_on"] for o in record["objects"]}
            for held, under in made:
                if held in resting:
                    assert resting[held] == under
        made_any += len(made)
    assert made_any >= 10


def test_a_data_set_with_stacks_records_what_rests_on_what(tmp_path: Path) -> None:
    out = tmp_path / "stacked"
    generate_dataset(DatasetConfig(scenes=3, out=out, seed=1002, workers=1, progress=False,
                                   stacks=2))  # fmt: skip
    (instances,) = out.rglob("instances.json")
    annotations = json.loads(instances.read_text())["annotations"]
    assert all("rests_on" in a for a in annotations)
    assert any(a["rests_on"] is not None for a in annotations)


def test_stacks_must_be_a_non_negative_integer() -> None:
    with pytest.raises(SimError, match="stacks"):
        DatasetConfig(stacks=-1)
    with pytest.raises(SimError, match="stacked_every"):
        DatasetConfig(stacked_every=-4)


def test_training_data_has_stacks_in_every_nth_scene_only() -> None:
    every = DatasetConfig(stacked_every=4)
    assert [every.stacks_of(i) for i in range(8)] == [0, 0, 0, STACKS, 0, 0, 0, STACKS]
    assert DatasetConfig().stacks_of(3) == 0
    assert DatasetConfig(stacks=1, stacked_every=4).stacks_of(2) == 1  # stacks wins where set


def test_support_sentences_name_what_lies_where_and_absent_ones_an_empty_carrier() -> None:
    families: set[str] = set()
    for seed in SEEDS:
        world, _ = stacked_world(seed, 8)
        with world:
            frame = render(world)
            record = with_support(scene_record(world, frame), world)
        objects = with_view(record["objects"], frame.K, frame.T_world_from_camera)
        by_id = {o["id"]: o for o in objects}
        for p in support_phrases(objects, random.Random(seed)):
            families.add(p.family)
            if p.family == "support":
                assert by_id[p.target_id]["rests_on"] == p.excluded[0], p
            elif p.family == "support-carrier":
                assert by_id[p.excluded[0]]["rests_on"] == p.target_id, p
            else:
                assert p.target_id is None
                landmark = p.text.split(" the ")[-1]
                carriers = [
                    o for o in objects if f"{o['color']} {o['category']}".endswith(landmark)
                ]
                assert carriers and all(
                    not any(q.get("rests_on") == c["id"] for q in objects) for c in carriers
                ), p
    assert families == set(SUPPORT_FAMILIES) | set(SUPPORT_ABSENT)
