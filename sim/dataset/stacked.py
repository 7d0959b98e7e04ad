"""Scenes with objects resting in and on others (issue 30's support relations), for evaluation.

    world, stacks = stacked_world(seed, objects=8)   # a seeded scene, then up to two stacks
    frame = render(world); record = scene_record(world, frame)
    with_support(record, world)      # each object's "rests_on": the id it lies in or on, or None

A seeded scene is laid out as always (`sim.scene`), then an object is set down upright over
the centre of another that can take it (`sim.support.refusal`: the robot's own capacity rules,
so a stack is one the robot could have made) and the world settles; a stack is kept when the
object then lies in or on that one (`sim.support.supports`) and nothing else moved more than
1 cm, else the world is put back as it was. Objects whose category has a look-alike are put
first, so that "the cup in the bowl" has another cup to be told from. Training data has such
scenes too, every Nth of its scenes (`DatasetConfig.stacked_every`, from the training set's own
seed); the support relations' evaluation set is seed 1003's, its rules developed on 1002's.
"""

from __future__ import annotations

import random

import numpy as np
import pybullet as p

from sim.scene import SceneConfig
from sim.support import place_relation, poses, refusal, supports
from sim.world import World

STACKS = 2  # at most this many objects set in or on others per scene
MOVED_M = 0.01  # a stack is kept when nothing else moved more than this
DROP_M = 0.005  # set down this far above the target's top


def _try_stack(world: World, held: int, target: int) -> bool:
    """Sets `held` down upright over the centre of `target`'s top and lets the world settle;
    whether it then lies in or on `target` with nothing else moved (else all is put back)."""
    state = p.saveState(physicsClientId=world.client)
    before = poses(world)
    spec = world.spec(held)
    top = world.aabb(target)[1][2]
    x, y = before[target].position[:2]
    z = top + 0.5 * spec.dims[2] + DROP_M
    orn = p.getQuaternionFromEuler((0.0, 0.0, random.Random(held).uniform(-np.pi, np.pi)))
    body = world.bodies[held]
    p.resetBasePositionAndOrientation(body, (x, y, z), orn, physicsClientId=world.client)
    p.resetBaseVelocity(body, (0, 0, 0), (0, 0, 0), physicsClientId=world.client)
    world.settle()
    after = poses(world)
    moved = (np.linalg.norm(after[i].position - before[i].position) for i in after if i != held)
    still = all(m <= MOVED_M for m in moved)
    ok = still and supports(world, held) == [target]
    if not ok:
        p.restoreState(state, physicsClientId=world.client)
    p.removeState(state, physicsClientId=world.client)
    return ok


def stacked_world(
    seed: int, objects: int = 8, stacks: int = STACKS
) -> tuple[World, list[tuple[int, int]]]:
    """The seeded scene (the arm in view, as `refground scene` renders it) with up to `stacks`
    objects set in or on others: the world and the (object, the one it lies in or on) pairs
    made."""
    world = World(SceneConfig(seed=seed, objects=objects), robot=True)
    rng = random.Random(f"stacked:{seed}")
    counts: dict[str, int] = {}
    for s in world.specs:
        counts[s.category] = counts.get(s.category, 0) + 1
    held_order = sorted(world.specs, key=lambda s: (counts[s.category] < 2, rng.random()))
    made: list[tuple[int, int]] = []
    used: set[int] = set()
    for held in held_order:
        if len(made) >= stacks:
            break
        if held.id in used:
            continue
        targets = [
            t for t in world.specs
            if t.id != held.id and t.id not in used and place_relation(t.category) is not None
            and refusal(held, t) is None
        ]  # fmt: skip
        rng.shuffle(targets)
        for target in targets:
            if _try_stack(world, held.id, target.id):
                made.append((held.id, target.id))
                used |= {held.id, target.id}
                break
    return world, made


def with_support(record: dict, world: World) -> dict:
    """`record` (a scene.json dict) with each object's "rests_on": the id of the object it lies
    in or on, None when it stands on the table."""
    for obj in record["objects"]:
        under = supports(world, obj["id"])
        obj["rests_on"] = under[0] if under else None
    return record
