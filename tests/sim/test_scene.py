"""The object library, the scene sampler and the settled world."""

from __future__ import annotations

import math
import time
from collections import Counter

import numpy as np
import pybullet as p
import pytest

from sim import (
    CATEGORIES,
    COLORS,
    SIZES,
    ObjectSpec,
    SceneConfig,
    SimError,
    World,
    create_body,
    render,
    sample_scene,
    save_scene,
    scene_record,
)
from sim.layout import in_workspace
from sim.objects import DIMS, footprint


def test_library_has_everyday_categories_one_word_colours_and_three_sizes() -> None:
    assert {"cup", "mug", "bottle", "can", "bowl", "box", "ball", "plate", "block"} <= set(
        CATEGORIES
    )
    assert len(COLORS) >= 8
    assert all(name.isalpha() and name.islower() for name in COLORS)
    assert SIZES == ("small", "medium", "large")
    for category in CATEGORIES:
        volumes = [math.prod(d) for d in DIMS[category]]
        assert volumes == sorted(volumes), category


def test_same_seed_gives_the_same_scene_and_other_seeds_differ() -> None:
    a = sample_scene(SceneConfig(seed=11, objects=12))
    assert a == sample_scene(SceneConfig(seed=11, objects=12))
    assert a != sample_scene(SceneConfig(seed=12, objects=12))
    assert [s.id for s in a] == list(range(1, 13))


@pytest.mark.parametrize("k", [1, 8, 15, 30])
def test_objects_lie_in_reach_and_do_not_overlap(k: int) -> None:
    for seed in range(40):
        specs = sample_scene(SceneConfig(seed=seed, objects=k))
        assert len(specs) == k
        for i, a in enumerate(specs):
            assert in_workspace(a.x, a.y), (seed, a)
            ax, ay, ar = footprint(a)
            for b in specs[i + 1 :]:
                bx, by, br = footprint(b)
                assert math.hypot(ax - bx, ay - by) >= ar + br, (seed, a, b)


def test_categories_repeat_in_most_scenes_sometimes_with_the_same_colour() -> None:
    repeated_category, repeated_pair = 0, 0
    for seed in range(200):
        specs = sample_scene(SceneConfig(seed=seed, objects=8))
        repeated_category += max(Counter(s.category for s in specs).values()) >= 2
        repeated_pair += max(Counter((s.category, s.color) for s in specs).values()) >= 2
    print(f"8 objects: category repeats in {repeated_category / 2:.0f} %, colour too in "
          f"{repeated_pair / 2:.0f} % of 200 scenes")  # fmt: skip
    assert repeated_category >= 0.8 * 200
    assert 0.15 * 200 <= repeated_pair <= 0.8 * 200


@pytest.mark.parametrize(
    "cfg", [{"seed": -1}, {"seed": "3"}, {"seed": 1.5}, {"objects": 0}, {"objects": 31}]
)
def test_bad_scene_config_is_refused(cfg: dict) -> None:
    with pytest.raises(SimError):
        SceneConfig(**cfg)


def test_thirty_objects_settle_where_they_were_placed_upright() -> None:
    with World(SceneConfig(seed=4, objects=30)) as world:
        assert len(world.bodies) == 30
        for spec in world.specs:
            pos, orn = world.object_pose(spec.id)
            assert math.hypot(pos[0] - spec.x, pos[1] - spec.y) < 0.003, spec
            assert abs(pos[2] - 0.5 * spec.dims[2]) < 0.003, spec
            up = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 2]
            assert up[2] > math.cos(math.radians(2)), spec


def _table_client() -> int:
    client = p.connect(p.DIRECT)
    p.setGravity(0, 0, -9.81, physicsClientId=client)
    table = p.createCollisionShape(p.GEOM_BOX, halfExtents=[1, 1, 0.05], physicsClientId=client)
    p.createMultiBody(0, table, -1, [0, 0, -0.05], physicsClientId=client)
    return client


@pytest.mark.parametrize(
    ("vessel", "size"), [("cup", "medium"), ("mug", "small"), ("bowl", "small")]
)
def test_hollow_objects_hold_a_ball_dropped_into_them(vessel: str, size: str) -> None:
    client = _table_client()
    try:
        dims = DIMS[vessel][SIZES.index(size)]
        create_body(client, ObjectSpec(1, vessel, "red", size, 0.0, 0.0, 0.0, dims))
        ball_dims = DIMS["ball"][0]
        ball = create_body(client, ObjectSpec(2, "ball", "blue", "small", 0.0, 0.0, 0.0, ball_dims))
        p.resetBasePositionAndOrientation(
            ball, [0, 0, dims[2] + 0.03], [0, 0, 0, 1], physicsClientId=client
        )
        for _ in range(480):
            p.stepSimulation(physicsClientId=client)
        (x, y, z), _ = p.getBasePositionAndOrientation(ball, physicsClientId=client)
        assert math.hypot(x, y) < 0.5 * dims[0]
        assert z < dims[2], "the ball should rest inside, below the rim"
    finally:
        p.disconnect(client)


def test_a_ball_on_the_table_stays_where_it_is() -> None:
    seed = next(
        s for s in range(100) if any(o.category == "ball" for o in sample_scene(SceneConfig(s, 8)))
    )
    with World(SceneConfig(seed=seed, objects=8), robot=False) as world:
        ball = next(s.id for s in world.specs if s.category == "ball")
        before = np.array(world.object_position(ball))
        for _ in range(480):
            p.stepSimulation(physicsClientId=world.client)
        assert np.linalg.norm(np.array(world.object_position(ball)) - before) < 0.002


def test_same_seed_gives_identical_scene_json(tmp_path) -> None:
    save_scene(tmp_path / "a", SceneConfig(seed=7, objects=10))
    save_scene(tmp_path / "b", SceneConfig(seed=7, objects=10))
    assert (tmp_path / "a/scene.json").read_bytes() == (tmp_path / "b/scene.json").read_bytes()
    assert (tmp_path / "a/rgb.png").read_bytes() == (tmp_path / "b/rgb.png").read_bytes()


def test_fifteen_object_scene_is_sampled_settled_and_rendered_within_a_second() -> None:
    times = []
    for _ in range(3):  # best of three: the machine is shared
        start = time.perf_counter()
        with World(SceneConfig(seed=5, objects=15)) as world:
            record = scene_record(world, render(world))
        times.append(time.perf_counter() - start)
    print(
        f"15-object scene: sample + settle + render + record {min(times) * 1000:.0f} ms (best of 3)"
    )
    assert len(record["objects"]) >= 10
    assert min(times) <= 1.0
