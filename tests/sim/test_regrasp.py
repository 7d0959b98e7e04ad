"""Taking the held object again when its grip does not get it onto the target (`sim.regrasp`)."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pytest

from sim import SceneConfig, World, regrasp
from sim.motion import Arm
from sim.regrasp import set_down_point
from sim.skills import UNREACHABLE, Robot, SkillResult
from sim.support import check_support, poses


@pytest.mark.slow
def test_a_bottle_held_from_above_is_taken_again_to_reach_down_into_a_far_bowl() -> None:
    """Scene 38: the gray bottle's forward grasps are blocked where it stands, so it is held from
    above, and from above the hand cannot reach down into the pink bowl half a metre out. It is
    set down in front of the robot and taken again with a grasp rehearsed with the place."""
    with World(SceneConfig(seed=38, objects=8)) as world:
        robot = Robot(world)
        picked = robot.pick(2)
        assert picked.ok and picked.grasp == "top-down"
        # With this grip no hover pose over the bowl plans at all.
        plans = list(robot._place_plans(2, 3))
        assert plans and all(not callable(plan) for plan in plans)
        before = poses(world)
        placed = robot.place(3)
        assert placed.ok and not placed.knocked, placed.reason
        assert robot.holding is None
        assert check_support(world, 2, 3, before).ok
        robot.close()


@pytest.mark.slow
def test_a_regrasp_that_fails_leaves_the_world_as_it_was(monkeypatch: pytest.MonkeyPatch) -> None:
    """The object is set down (rehearsed), but no grasp is rehearsed after it: the place's own
    failure is the answer, the object is still held and nothing moved (1e-6)."""
    with World(SceneConfig(seed=38, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(2).ok
        positions = {i: np.array(world.object_position(i)) for i in world.bodies}
        q = robot.arm.q()
        monkeypatch.setattr(regrasp, "REGRASP_PICKS", 0)
        placed = robot.place(3)
        assert not placed.ok and placed.cause == UNREACHABLE, placed
        assert robot.holding == 2
        assert np.abs(robot.arm.q() - q).max() < 1e-6
        for i, pos in positions.items():
            assert np.abs(np.array(world.object_position(i)) - pos).max() < 1e-6
        robot.close()


@pytest.mark.slow
def test_a_mug_that_falls_from_a_top_grip_in_every_rehearsal_is_taken_again(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Scene 134: the purple mug (7.2 cm wide) is held from above, and let go onto the blue can
    (6 cm) it falls onto the table in every rehearsal. Set down and taken again by another grip,
    it stands on the can; without the regrasp the place fails, the mug still held by the same
    grip. (Scene 137's cup, this test's scene before, now goes into its bowl from above.)"""
    for regrasps in (False, True):
        with World(SceneConfig(seed=134, objects=8)) as world:
            robot = Robot(world)
            assert (world.spec(5).category, world.spec(8).category) == ("mug", "can")
            picked = robot.pick(5)
            assert picked.ok and picked.grasp == "top-down", picked
            held = robot._held_family
            assert held is not None and held[0] == "top-down"
            if not regrasps:
                monkeypatch.setattr("sim.skills.REGRASP_MIN", 99)
            before = poses(world)
            placed = robot.place(8)
            monkeypatch.undo()
            if regrasps:
                assert placed.ok and not placed.knocked, placed.reason
                assert robot.holding is None and check_support(world, 5, 8, before).ok
            else:
                assert not placed.ok and placed.rehearsals == 5 and robot.holding == 5, placed
                assert robot._held_family == held
            robot.close()


@pytest.mark.slow
def test_a_watched_arm_carries_out_the_regrasp_it_rehearsed(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A viewer's arm (as the app's) runs the kept regrasp of scene 38's bottle again from the
    saved state, with the rehearsals the first run had: the bottle ends in the bowl, not set
    down on the table with the rehearsals spent."""
    calls: list[int] = []

    def counted(*args: Any, **kwargs: Any) -> SkillResult:
        calls.append(1)
        return regrasp.regrasp(*args, **kwargs)

    monkeypatch.setattr("sim.skills.regrasp", counted)
    with World(SceneConfig(seed=38, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(2).ok
        watched = Arm(world.client, world.robot_body, robot.kin, robot.config.motion)
        watched.commands = robot.quiet_arm.commands
        robot.arm = watched
        before = poses(world)
        placed = robot.place(3)
        assert calls and placed.ok, placed.reason
        assert robot.holding is None and check_support(world, 2, 3, before).ok
        robot.close()


def test_the_set_down_point_is_free_and_within_reach() -> None:
    with World(SceneConfig(seed=38, objects=8)) as world:
        robot = Robot(world)
        point = set_down_point(robot, world.spec(2), 3)
        assert point is not None
        assert 0.28 <= float(np.linalg.norm(point)) <= 0.4
        for i in world.bodies:
            if i != 2:
                assert np.linalg.norm(np.array(world.object_position(i))[:2] - point) > 0.05
        robot.close()


@pytest.mark.slow
def test_rehearsal_time_put_back_counts_a_nested_rehearsal_once() -> None:
    """Scene 142: the can held from above falls off the block in every place rehearsed, and in
    the regrasp's places, all inside the regrasp's own rehearsal, which is put back too. The
    time reported as put back is at most the request's wall time (counted twice, nested and
    outer, it was 17.7 s of a 12.0 s place)."""
    with World(SceneConfig(seed=142, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(5).ok
        counted, start = robot.rehearsal_s, time.perf_counter()
        placed = robot.place(6)
        wall = time.perf_counter() - start
        assert not placed.ok and placed.rehearsals == 5, placed
        assert 0.0 < robot.rehearsal_s - counted <= wall
        robot.close()
