"""Where no rehearsal of a request ends without a flaw, the first that ended ok with one is run
once more, and where that run fails, kept as its rehearsal ended (pybullet's saved state leaves
out the solver's contact cache, so a second run may end otherwise)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pybullet as p
import pytest

from sim import SceneConfig, World
from sim.grip import hold_flaw
from sim.skills import Robot


@pytest.mark.slow
def test_a_ball_held_above_its_middle_out_of_a_bowl_is_kept_as_rehearsed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """bench --beyond seed 2241: the pink ball put into the black bowl, then taken out again (to
    put it back). Every top-down grasp holds it above its middle or drops it; the one that held
    it, run again from the saved start, slipped out, and nothing was picked."""
    with World(SceneConfig(seed=2241, objects=8)) as world:
        robot = Robot(world)
        assert (world.spec(8).category, world.spec(6).category) == ("ball", "bowl")
        assert robot.pick(8).ok and robot.place(6).ok
        runs: list[tuple[bool, np.ndarray | None]] = []
        run_pick: Callable[..., Any] = Robot._run_pick

        def counted(self: Robot, *args: Any, **kwargs: Any) -> Any:
            result = run_pick(self, *args, **kwargs)
            held = np.array(world.object_position(8)) if result.ok else None
            runs.append((bool(result.ok), held))
            return result

        monkeypatch.setattr(Robot, "_run_pick", counted)
        picked = robot.pick(8)
        assert picked.ok and robot.holding == 8, picked
        assert hold_flaw(world, robot.arm, 8) == "it is held above its middle"
        # the run once more counted among the rehearsals; the ball where the first that held
        # it left it, not where that run did
        assert len(runs) == picked.rehearsals and not runs[-1][0]
        ends = [end for ok, end in runs if ok and end is not None]
        assert ends and np.allclose(world.object_position(8), ends[0], atol=1e-9)
        robot.close()


def test_a_ball_turned_in_the_fingers_is_not_held_askew() -> None:
    """A ball has no upright: turned any way in the fingers it is not askew (bench --beyond seed
    18's ball, rolled over in the bowl it was put in, counted as askew in every grasp that took it
    out; the flaw that remains is a grip above its middle)."""
    with World(SceneConfig(seed=2241, objects=8)) as world:
        robot = Robot(world)
        assert world.spec(8).category == "ball" and robot.pick(8).ok
        pos, _ = world.object_pose(8)
        over = p.getQuaternionFromEuler((math.pi / 2, 0.0, 0.0))
        p.resetBasePositionAndOrientation(world.bodies[8], pos.tolist(), over, world.client)
        assert hold_flaw(world, robot.arm, 8) != "it hangs askew in the gripper"
        robot.close()
