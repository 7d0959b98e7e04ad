"""A bowl's rim is found on its own wall, whatever stands round it (sim.grasps.wall_radius)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from sim.grasps import horizontal, rim_grasps, wall_radius
from sim.scene import SceneConfig
from sim.skills import Robot
from sim.support import leans
from sim.world import World

SEED, INNER, OUTER = 35, 2, 7  # a green bowl 13.5 cm wide and a yellow one 17.1 cm wide


def _radii(world: World, object_id: int) -> list[float | None]:
    spec, pos = world.spec(object_id), np.asarray(world.object_position(object_id))
    z = pos[2] + 0.5 * spec.dims[2] - 0.008
    body = world.bodies[object_id]
    axis = np.array([pos[0], pos[1], z])
    return [
        wall_radius(world.client, body, axis, horizontal(k * math.pi / 6), spec.dims[0])
        for k in range(12)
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
        spec, (pos, orn) = world.spec(INNER), world.object_pose(INNER)
        grasps = rim_grasps(world.client, world.bodies[INNER], spec, pos, orn)
        assert len(grasps) == 12


# Spent seed 2781: a blue bowl 14.1 cm wide put in an orange one 17.2 cm wide leans 17 degrees
# on its rim; pinched at the height of an upright bowl's rim, the outer finger closed on the
# orange bowl and every grasp slipped ("put it back" could not take it out).
LEANING_SEED, LEANING, WIDER = 2781, 4, 7


@pytest.mark.slow
def test_a_bowl_leaning_in_a_wider_one_is_taken_out_by_its_own_rim() -> None:
    with World(SceneConfig(seed=LEANING_SEED, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(LEANING).ok
        assert robot.place(WIDER).ok
        _, orn = world.object_pose(LEANING)
        assert math.degrees(leans(orn)) > 8.0  # it leans on the wider bowl's wall
        rims = [
            g.position[2]
            for g in rim_grasps(
                world.client,
                world.bodies[LEANING],
                world.spec(LEANING),
                *world.object_pose(LEANING),
            )
        ]
        assert max(rims) - min(rims) > 0.02  # one side of its rim is higher than the other
        robot.home()
        result = robot.pick(LEANING)
        assert result.ok, result.reason
        assert robot.holding == LEANING
