"""Issue 31's bench (app/bench/beyond/): its tasks, its scripted person and its scoring on the
real simulator, and its question dialogue through the real manager and models, on one scene."""

from __future__ import annotations

import random
from collections import Counter

import numpy as np
import pybullet as p
import pytest
import torch

from app.bench.beyond import run_scene
from app.bench.beyond.acts import (
    SetUser,
    choose_names,
    choose_set,
    choose_sets,
    footprint,
    name_wrong,
    put_back_wrong,
    score_set,
    set_commands,
    top_area,
)
from app.bench.beyond.common import plural
from app.bench.beyond.questions import (
    QUESTION_KINDS,
    count_questions,
    named_categories,
    said_count,
    says_what_it_can_do,
)
from app.bridge import TORCH_THREADS
from app.bridge.dialog_session import truth_objects
from dialog import Highlight, State, Turn
from grounding import Grounder
from sim import Robot, SceneConfig, World, poses, refusal

SEED = 0  # 8 objects: two balls, every one graspable, and a gray bowl that takes both


def _turn(boxes: list, names: dict | None = None, say: str = "") -> Turn:
    shown = tuple(Highlight(tuple(b), None, "") for b in boxes)
    highlight = shown[0] if len(shown) == 1 else None
    return Turn(say, State.AWAIT_COMMAND, highlight, None, None,
                highlights=shown if len(shown) > 1 else (), names=names or {})  # fmt: skip


def test_the_answers_are_read_as_a_person_reads_them() -> None:
    assert said_count("I see three cups.") == 3
    assert said_count("I see only one red block. Do you mean the red block?") == 1
    assert said_count("I don't see any balls.") == 0
    assert said_count("Sorry, I did not understand that.") is None
    assert named_categories("I see two yellow bottles, a red cup and three boxes.") == {
        "bottle", "cup", "box",
    }  # fmt: skip
    assert named_categories("I see a cupboard") == set()
    assert (plural("box"), plural("cup")) == ("boxes", "cups")
    assert says_what_it_can_do("Sorry, I did not understand 'x'. I can pick things up and ...")
    assert not says_what_it_can_do("Sorry, I did not understand 'x'. What should I pick up?")


def test_a_set_task_is_chosen_answered_and_scored_by_the_simulator() -> None:
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        robot = Robot(world)
        try:
            task = choose_set(world, robot.graspable, random.Random(1))
            assert task is not None
            specs = {s.id: s for s in world.specs}
            meant = [
                s.id for s in world.specs
                if " ".join(w for w in (s.color, s.category) if w in task.one.split()) == task.one
            ]  # fmt: skip
            assert sorted(meant) == list(task.members) and len(task.members) >= 2
            assert all(refusal(specs[i], specs[task.target]) is None for i in task.members)
            area = sum(footprint(specs[i].dims, specs[i].category) for i in task.members)
            assert area <= 0.5 * top_area(world, task.target)
            command, where = set_commands(task, random.Random(2))
            assert plural(task.one) in command or task.one in command
            assert where is None or task.target_name in where

            # The person: yes to exactly the set, a correction for an extra one, no otherwise.
            objects = {o["id"]: o for o in truth_objects(world)}
            user = SetUser(world, members=task.members, target=task.target)
            boxes = [objects[i]["box"] for i in task.members]
            assert user.answer(_turn(boxes), None) == "yes"
            assert user.answer(_turn(boxes[:1] + boxes[:1]), None) == "no"
            extra = next(
                o for o in objects.values()
                if o["id"] not in (*task.members, task.target)
                and all(objects[i]["color"] != o["color"] for i in task.members)
            )  # fmt: skip
            assert user.answer(_turn([*boxes, extra["box"]]), None) == (
                f"not the {extra['color']} one"
            )
            assert user.answer(_turn([objects[task.target]["box"]]), None) == "yes"
            assert user.answer(_turn([boxes[0]]), None) == "no"

            before = poses(world)
            assert "not moved" in score_set(world, task, before)  # nothing moved yet: not done
            for i in task.members:
                picked, placed = robot.pick_and_place(i, task.target)
                assert picked.ok and placed.ok, (picked.reason, placed.reason)
            assert score_set(world, task, before) == ""
            # Another object pushed 5 cm: not done.
            other = next(i for i in world.bodies if i not in (*task.members, task.target))
            pos, orn = world.object_pose(other)
            body = world.bodies[other]
            p.resetBasePositionAndOrientation(
                body, (pos[0] + 0.05, pos[1], pos[2]), orn, physicsClientId=world.client
            )
            assert "moved" in score_set(world, task, before)
        finally:
            robot.close()


def test_every_set_a_scene_offers_is_a_task_of_its_own() -> None:
    # Scene 2722 of 8: two balls (both yellow) and bottles (one red) with plates to take them.
    with World(SceneConfig(seed=2722, objects=8)) as world:
        robot = Robot(world)
        try:
            sets = choose_sets(world, robot.graspable, random.Random(5))
            first = choose_set(world, robot.graspable, random.Random(5))
        finally:
            robot.close()
    assert first is not None and sets[0] == first
    assert len(sets) == 3 and len({t.members for t in sets}) == 3  # "ball" = "yellow ball"
    assert {t.one for t in sets} >= {"bottle", "red bottle"}


def test_names_and_put_back_are_scored_by_where_the_object_is() -> None:
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        robot = Robot(world)
        try:
            plan = choose_names(world, robot.graspable, random.Random(3))
            assert plan is not None
            ids = {plan.x["id"], plan.a["id"], plan.b["id"], plan.c["id"]}
            assert len(ids) == 4  # the named object is never one acted on
            x = plan.x["id"]
            box = next(o["box"] for o in truth_objects(world) if o["id"] == x)
            other = next(o["box"] for o in truth_objects(world) if o["id"] != x)
            assert name_wrong(world, _turn([box], {"my ball": x}), x, "my ball") == ""
            assert "names" in name_wrong(world, _turn([box], {}), x, "my ball")
            assert "highlight" in name_wrong(world, _turn([other], {"my ball": x}), x, "my ball")

            where = world.object_position(x)
            assert put_back_wrong(world, x, where, None) == ""
            assert put_back_wrong(world, x, where, x) == "it is still held"
            moved = (where[0] + 0.03, where[1], where[2])
            assert "cm from where it was" in put_back_wrong(world, x, moved, None)
        finally:
            robot.close()


@pytest.mark.slow
def test_the_question_dialogue_runs_through_the_manager_and_never_acts() -> None:
    torch.set_num_threads(TORCH_THREADS)
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        asked = count_questions(world, random.Random(f"{SEED}:questions"))
        by_cat = Counter(s.category for s in world.specs)
        text, n = asked[0]
        assert any(plural(c) in text and by_cat[c] == n for c in by_cat)
    tasks = run_scene(SEED, Grounder(), kinds=QUESTION_KINDS)
    assert {t.kind for t in tasks} == set(QUESTION_KINDS)
    assert sum(t.kind == "not understood" for t in tasks) == 4
    for t in tasks:
        assert "it acted" not in t.why and "failures" not in t.why, t
        assert t.ok == (t.why == ""), t
    assert np.isfinite([t.seconds for t in tasks]).all()


def test_beyond_is_refused_beside_another_suite(capsys: pytest.CaptureFixture[str]) -> None:
    from app.cli import main

    assert main(["bench", "--suite", "robot", "--beyond"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--beyond is a part of --suite dialog" in err
