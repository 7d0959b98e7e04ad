"""What sim tests share, as fixtures (test modules cannot import conftest under importlib)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pybullet as p
import pytest

from sim.world import World


def world_state(world: World) -> np.ndarray:
    """Every object's pose and velocity and every joint's angle, flat: what a rehearsal that
    fails must give back."""
    out = []
    for body in world.bodies.values():
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
        lin, ang = p.getBaseVelocity(body, physicsClientId=world.client)
        out += [*pos, *orn, *lin, *ang]
    assert world.robot_body is not None
    joints = range(p.getNumJoints(world.robot_body, physicsClientId=world.client))
    out += [s[0] for s in p.getJointStates(world.robot_body, joints, physicsClientId=world.client)]
    return np.array(out)


@pytest.fixture
def snapshot() -> Callable[[World], np.ndarray]:
    """`world_state`, as a fixture."""
    return world_state
