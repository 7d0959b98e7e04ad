"""A bowl's rim is found on its own wall, whatever stands round it (sim.grasps.wall_radius)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p

from sim.grasps import rim_grasps, wall_radius
from sim.scene import SceneConfig
from sim.world import World

SEED, INNER, OUTER = 35, 2, 7  # a green bowl 13.5 cm wide and a yellow one 17.1 cm wide


def _radii(world: World, object_id: int) -> list[float | None]:
    spec, pos = world.spec(object_id), np.asarray(world.object_position(object_id))
    z = pos[2] + 0.5 * spec.dims[2] - 0.008
    body = world.bodies[object_id]
    return [
        wall_radius(world.client, body, pos, k * math.pi / 6, z, spec.dims[0]) for k in range(12)
    ]


def test_a_bowl_nested_in_another_is_pinched_at_its_own_rim() -> None:
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        alone = _radii(world, INNER)
        assert all(r is not None for r in alone)
        # Set it down in the wider bowl (as a place leaves it) and let it settle there.
        ox, oy, oz = world.object_position(OUTER)
        _, orn = world.object_pose(INNER)
        p.resetBasePositionAndOrientation(
            world.bodies[INNER], (ox, oy, oz + 0.04), orn.tolist(), physicsClientId=world.client
        )
        world.settle()
        nested = _radii(world, INNER)
        assert all(r is not None for r in nested), nested  # the outer bowl's wall was hit first
        assert max(abs(a - b) for a, b in zip(alone, nested, strict=True)) < 0.003  # type: ignore[operator]
        spec, pos = world.spec(INNER), np.asarray(world.object_position(INNER))
        grasps = rim_grasps(world.client, world.bodies[INNER], spec, pos)
        assert len(grasps) == 12
