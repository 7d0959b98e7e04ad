"""The guarded place and its rehearsal: every target kind from both grasp kinds, a rehearsal
that fails puts the world back exactly, a kept one is what running the plan again gives, and
what falls off the table lands on the floor."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np
import pybullet as p
import pytest

from sim import SceneConfig, World
from sim.place import Hover
from sim.rehearsal import Rehearsal
from sim.release import _stand_up
from sim.skills import FELL, Robot, SkillResult
from sim.support import check_support, poses
from sim.world import FLOOR_Z

# (grasp kind, target category): (seed, pick id, target id) in scenes of 8 objects, found by
# trying every pair of seeds 0-4 in turn (then seeds 5-59 for the kinds those lacked).
CASES = {
    ("top-down", "plate"): (0, 3, 1),
    ("top-down", "box"): (1, 1, 8),
    ("top-down", "block"): (1, 3, 2),
    ("top-down", "can"): (1, 2, 7),
    ("top-down", "bowl"): (0, 3, 5),
    ("top-down", "mug"): (4, 4, 3),
    ("top-down", "cup"): (12, 2, 7),
    ("forward", "box"): (5, 3, 7),
    ("forward", "block"): (7, 5, 1),
    ("forward", "plate"): (0, 2, 1),
    ("forward", "bowl"): (0, 2, 3),
    ("forward", "can"): (4, 3, 7),
    ("forward", "mug"): (4, 7, 3),
}


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "category"), sorted(CASES))
def test_a_guarded_place_rests_on_or_in_each_target_kind(kind: str, category: str) -> None:
    seed, pick_id, target_id = CASES[(kind, category)]
    with World(SceneConfig(seed=seed, objects=8)) as world:
        assert world.spec(target_id).category == category
        robot = Robot(world)
        before = poses(world)
        picked, placed = robot.pick_and_place(pick_id, target_id)
        robot.close()
        assert picked.ok and picked.grasp == kind, picked.reason
        assert placed.ok and not placed.knocked, placed.reason
        # The support check again, on its own, after more time: the object stays.
        for _ in range(240):
            p.stepSimulation(physicsClientId=world.client)
        assert check_support(world, pick_id, target_id, before).ok


@pytest.mark.slow
def test_a_rehearsal_that_fails_leaves_the_world_exactly_as_it_was(
    snapshot: Callable[[World], np.ndarray],
) -> None:
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(3).ok
        state, holding, steps = snapshot(world), robot.holding, robot.arm.steps
        plans = list(robot._place_plans(3, 1))
        plan = next(a for a in plans if not isinstance(a, SkillResult))

        def fails() -> SkillResult:
            plan()  # the whole place, then judged a failure
            return SkillResult(False, None, "judged a failure", 1, FELL)

        result = robot._try(fails)
        assert not result.ok and result.reason == "judged a failure"
        assert np.abs(snapshot(world) - state).max() < 1e-6
        assert robot.holding == holding and robot.arm.steps > steps
        # The arm still holds the object: a place after the put-back works.
        assert robot.place(1).ok
        robot.close()


@pytest.mark.slow
def test_a_kept_rehearsal_ends_about_where_running_the_plan_again_does() -> None:
    """The app's replay: the same plan from the restored state ends ok, the held object within
    2 cm of where the rehearsal left it (pybullet does not save the contact cache)."""
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(3).ok
        plan = next(a for a in robot._place_plans(3, 1) if not isinstance(a, SkillResult))
        with Rehearsal(world, robot.arm, (robot.holding, robot._held_offset)) as take:
            assert isinstance(plan, partial) and plan().ok
            rehearsed = np.array(world.object_position(3))
            robot.holding, robot._held_offset = take.restore()
            assert robot.holding == 3 and plan().ok
            assert np.linalg.norm(np.array(world.object_position(3)) - rehearsed) < 0.02
        robot.close()


def test_an_object_knocked_off_the_table_lands_on_the_floor_and_is_named() -> None:
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        before = robot._positions()
        body = world.bodies[4]
        _, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
        p.resetBasePositionAndOrientation(body, (1.2, 0.0, 0.1), orn, physicsClientId=world.client)
        for _ in range(3 * 240):
            p.stepSimulation(physicsClientId=world.client)
        z = world.object_position(4)[2]
        assert np.isfinite(z) and FLOOR_Z - 0.01 < z < FLOOR_Z + max(world.spec(4).dims)
        assert world.off_table(4) and not world.off_table(5)
        knocked = robot._knocked(before, 3)
        assert knocked == (4,)
        assert robot._knock_reason(knocked) == f"{world.name_of(body)} fell off the table"
        robot.close()


@pytest.mark.slow
def test_a_grasp_that_leaves_the_object_askew_gives_way_to_a_straighter_one() -> None:
    """Scene 36: the first top-down grasp of the black mug holds it 58 degrees from upright, and
    it fell on the way to the plate; the next grasp, rehearsed, holds it straighter."""
    with World(SceneConfig(seed=36, objects=8)) as world:
        robot = Robot(world)
        picked = robot.pick(4)
        assert picked.ok and picked.rehearsals >= 2
        _, orn = world.object_pose(4)
        assert np.degrees(np.arccos(abs(p.getMatrixFromQuaternion(orn.tolist())[8]))) < 45
        assert robot.place(3).ok
        robot.close()


@pytest.mark.slow
def test_a_cup_held_from_above_is_let_go_in_a_bowl_its_fingertips_touch() -> None:
    """Seed 69: a 6 cm cup set on the red bowl's floor, held from above near its top. Opening,
    the fingertips meet the bowl's sloped wall at once; stopped there, the cup stayed wedged
    between them and was lifted out again with the hand ("still caught in the gripper"), in
    three rehearsals before a fourth let it go. Rising a little while opening
    (`sim.release._let_go`), the first plan rehearsed leaves it in the bowl."""
    with World(SceneConfig(seed=69, objects=8)) as world:
        robot = Robot(world)
        assert world.spec(4).category == "cup" and world.spec(7).category == "bowl"
        picked = robot.pick(4)
        assert picked.ok and picked.grasp == "top-down"
        placed = robot.place(7)
        assert placed.ok, placed.reason
        assert placed.rehearsals == 1
        robot.close()


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "held"), [(0, 5), (12, 4)])
def test_an_object_held_askew_is_stood_up_by_turning_the_hand_about_it(
    seed: int, held: int
) -> None:
    """Seeds 0 and 12: a bowl held by its rim hangs 29 and 32 degrees over after the pick. The
    turn a hover makes before going down (`sim.release._stand_up`: the hand turned about the
    object's centre by as far as it leans) stands either within 3 degrees. (Seed 22's box, used
    here before, hangs 15 or 21 degrees over by the solver's contact state, which the planning
    of more grasps before its pick changes; at 21 the arm at the carry pose cannot turn that
    far.)"""
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(held).ok
        position, orientation = robot.arm.ee_pose()
        spot = np.asarray(world.object_position(held))[:2]
        hover = Hover(position, orientation, robot.arm.q(), np.array([robot.arm.q()]), 0.05, spot)
        assert _lean(world, held) > 10
        turned = _stand_up(world, robot.arm, world.spec(held), hover)
        robot.arm.hold(int(0.3 / robot.arm.dt))
        assert turned is not hover
        assert _lean(world, held) < 3
        assert np.allclose(turned.q, robot.arm.q(), atol=0.05)
        robot.close()


def _lean(world: World, object_id: int) -> float:
    """Degrees the object leans from upright."""
    _, orn = world.object_pose(object_id)
    return float(np.degrees(np.arccos(min(1.0, p.getMatrixFromQuaternion(orn.tolist())[8]))))


def _picked_and_placed(seed: int, held: int, target: int) -> None:
    """Scene `seed` of 8: object `held` is picked and placed on or in `target`."""
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(held).ok
        placed = robot.place(target)
        assert placed.ok, placed.reason
        robot.close()


@pytest.mark.slow
def test_hovers_with_no_upright_way_do_not_use_up_the_search_for_a_free_one() -> None:
    """Scene 2: a bowl held by its rim, to the plate beyond the pink ball. Among the first 24
    hover options, 12 ways are blocked by the ball or a cup and 4 find no way that keeps the
    bowl upright; counting those 4 as blocked ended the search (16) one option before the first
    free way, and nothing was rehearsed."""
    _picked_and_placed(2, 7, 2)


@pytest.mark.slow
def test_a_held_bottle_goes_around_a_bottle_between_it_and_the_bowl() -> None:
    """Scene 75: the purple bottle stands between the carry pose and the bowl, too tall to rise
    over with a bottle hanging from the hand; the way through a point beside it is free."""
    _picked_and_placed(75, 6, 8)


@pytest.mark.slow
def test_a_ball_wedged_in_a_cup_is_judged_at_rest() -> None:
    """Scene 23: the orange ball comes to rest in the blue cup's tapering wall, where friction
    carries two thirds of its weight; the normal forces alone once said "it is still moving"."""
    with World(SceneConfig(seed=23, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(6).ok
        before = poses(world)
        placed = robot.place(3)
        assert placed.ok, placed.reason
        for _ in range(240):
            p.stepSimulation(physicsClientId=world.client)
        verdict = check_support(world, 6, 3, before)
        assert verdict.ok and verdict.carried["3"] < 0.5, verdict
        robot.close()
