"""A way to a pose where the arm already touches something is blocked there: found by checking
that one pose, not by searching the ways to it (sim.transit), and such poses do not count
among the hover poses found blocked after which a place gives up (sim.place)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from sim import SceneConfig, World
from sim.grasps import TOP_DOWN, candidates
from sim.motion import Arm
from sim.skills import Robot
from sim.transit import NoWay


def _counting_glides(monkeypatch: pytest.MonkeyPatch) -> dict[str, int]:
    """Counts the arm's Cartesian lines planned (each a run of IK), the real ones still made."""
    count = {"glides": 0}
    glide: Callable[..., Any] = Arm.glide

    def counted(self: Arm, *args: Any, **kwargs: Any) -> Any:
        count["glides"] += 1
        return glide(self, *args, **kwargs)

    monkeypatch.setattr(Arm, "glide", counted)
    return count


def test_a_goal_inside_an_object_is_blocked_by_it_without_a_search(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    with World(SceneConfig(seed=98, objects=8)) as world:
        robot = Robot(world)
        # The hand as it grasps the gray can from above, 8 cm lower: its palm in the can.
        can = world.spec(1)
        assert can.category == "can"
        grasp = candidates(world.client, world.bodies[1], can, TOP_DOWN, robot.config.grasp)[0]
        goal = grasp.position - np.array([0.0, 0.0, 0.08])
        q_goal = robot.kin.ik(goal, grasp.orientation, seed=robot.arm.q())
        assert q_goal is not None
        count = _counting_glides(monkeypatch)
        q_now = robot.arm.q()
        way = robot.transit.to(q_now, goal, grasp.orientation, q_goal, world.obstacles(), None)
        assert isinstance(way, NoWay)
        assert way.at_goal and way.blocked_by == world.bodies[1]
        assert way.reason == "the way is blocked by the gray can"
        assert count["glides"] == 0
        robot.close()


@pytest.mark.slow
def test_hover_poses_touching_the_plate_are_not_searched(monkeypatch: pytest.MonkeyPatch) -> None:
    # Dev pairs seed 98: the cup onto the plate, its first 42 hover poses each without a way,
    # most of them with the fingers or the cup in the plate or its neighbours; each was searched
    # (524 Cartesian lines planned, 14.5 s) before one was found 1 rehearsal placed.
    with World(SceneConfig(seed=98, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(7).ok
        count = _counting_glides(monkeypatch)
        placed = robot.place(8)
        assert placed.ok, placed.reason
        assert count["glides"] < 250
        robot.close()
