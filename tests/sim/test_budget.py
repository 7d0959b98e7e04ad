"""The rehearsals one request may take (`sim.rehearsal.Budget`; a pick and the place of what it
took are one), and a pick's rehearsals moving on from a grasp that slipped to one that differs
from it (`sim.grasps.Grasp.family`)."""

from __future__ import annotations

import math
from collections.abc import Callable
from functools import partial

import numpy as np
import pybullet as p
import pytest

from sim import SceneConfig, World
from sim.grasps import FORWARD, TOP_DOWN, Family, Grasp, GraspConfig, candidates
from sim.objects import ObjectSpec
from sim.rehearsal import REQUEST_REHEARSALS, Budget
from sim.skills import FELL, SLIPPED, Robot, RobotConfig, SkillResult
from sim.support import on_table


def test_a_budget_counts_one_request_and_nested_ones_share_it() -> None:
    budget = Budget(3)
    assert budget.take() and budget.left is None  # no request under way: no limit
    with budget.request():
        assert budget.take()
        with budget.request():  # a place inside a pick and place
            assert budget.take() and budget.take()
            assert budget.spent and not budget.take()
        assert budget.spent  # the inner one did not refill it
    assert budget.left is None and not budget.spent
    with budget.request():
        assert budget.left == 3
    with pytest.raises(ValueError):
        Budget(0)
    assert Robot.pick.__name__ == "pick" and REQUEST_REHEARSALS >= 2


def test_a_pick_hands_what_it_left_to_the_place_that_follows_it() -> None:
    budget = Budget(5)
    with budget.request():  # a pick that took two rehearsals and held
        assert budget.take() and budget.take()
        budget.hand_on()
    assert budget.rest == 3
    with budget.request(follows=True):  # the place of what it took
        assert budget.left == 3
    assert budget.rest is None  # used once
    with budget.request(follows=True):  # a second place after that one failed: a new request
        assert budget.left == 5
    with budget.request():
        budget.hand_on()
    with budget.request():  # what does not follow (another pick) starts afresh
        assert budget.left == 5
    assert budget.rest is None


@pytest.mark.slow
def test_a_request_rehearses_no_more_than_its_budget_and_leaves_the_world_as_it_was(
    snapshot: Callable[[World], np.ndarray],
) -> None:
    """Five place plans that each run the whole place and are judged failures: a budget of two
    runs two, puts everything back (1e-6), answers with what they found; a place asked for in the
    same request is not rehearsed at all and says why; a new request has its budget again."""
    with World(SceneConfig(seed=0, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(3).ok
        state, steps = snapshot(world), robot.arm.steps
        plan = next(a for a in robot._place_plans(3, 1) if not isinstance(a, SkillResult))
        ran: list[int] = []

        def fails() -> SkillResult:
            plan()
            ran.append(1)
            return SkillResult(False, None, "judged a failure", 1, FELL)

        robot.budget = Budget(2)
        with robot.budget.request():
            result = robot._rehearse([fails] * 5, limit=5)
            assert len(ran) == 2 and result.rehearsals == 2
            assert not result.ok and result.reason == "judged a failure"
            again = robot.place(1)
            assert not again.ok and "2 rehearsals one request may take" in (again.reason or "")
        assert robot.arm.steps > steps and robot.holding == 3
        assert np.abs(snapshot(world) - state).max() < 1e-6
        placed = robot.place(1)
        assert placed.ok and 1 <= placed.rehearsals <= 2, placed
        robot.close()


def test_a_round_objects_turned_and_flipped_top_down_grasps_are_one_family() -> None:
    with World(SceneConfig(seed=1, objects=8)) as world:
        body, spec = world.bodies[7], world.spec(7)  # a 12.6 cm can
        grasps = candidates(world.client, body, spec, TOP_DOWN, GraspConfig())
        families = [g.family(round_object=True) for g in grasps]
        level = [f for g, f in zip(grasps, families, strict=True) if g.approach[2] < -0.999]
        # From straight above: the usual grip and the pinch 5 mm below the top, each turned about
        # the can's axis and flipped (4 x 2 of each); leaning 20 and 35 degrees: other families.
        assert len(set(level)) == 2 and all(level.count(f) == 8 for f in set(level))
        assert len(set(families)) > 2


def test_pinches_at_other_places_on_a_bowls_rim_are_other_families() -> None:
    """A bowl is round, but where on its rim the fingers pinch is the grip: the neighbours and
    the table differ there (after pointing at dev seed 19's bowl, one rim pinch slipped, and with
    every pinch one family no rim grasp was left to try)."""
    with World(SceneConfig(seed=24, objects=10)) as world:
        body, spec = world.bodies[6], world.spec(6)  # a 4.3 cm bowl
        assert spec.category == "bowl"
        grasps = candidates(world.client, body, spec, TOP_DOWN, GraspConfig())
        families = [g.family(round_object=True) for g in grasps]
        assert len(grasps) >= 8 and len(set(families)) >= len(grasps) // 2
        for a, fa in zip(grasps, families, strict=True):
            for b, fb in zip(grasps, families, strict=True):
                apart = math.degrees(math.acos(np.clip(np.dot(_out(a), _out(b)), -1.0, 1.0)))
                if apart >= 45.0:
                    assert fa != fb
                if apart < 1.0:
                    assert fa == fb


def _out(grasp: Grasp) -> np.ndarray:
    """The horizontal way out from the bowl's axis that a rim pinch's fingers close along."""
    x = np.array(p.getMatrixFromQuaternion(grasp.orientation.tolist())).reshape(3, 3)[:2, 0]
    return x / np.linalg.norm(x)


def _slipping(
    robot: Robot, spec: ObjectSpec, round_object: bool, most: int | None = None
) -> list[Family]:
    """The families of the pick plans rehearsed in their order (at most `most`), each of which
    must slip."""
    rehearsed: list[Family] = []
    for plan in robot._pick_plans(spec):
        if isinstance(plan, SkillResult):
            continue
        assert isinstance(plan, partial)
        result = robot._try(plan)
        assert not result.ok and result.cause == SLIPPED, result
        rehearsed.append(plan.args[1].family(round_object=round_object))
        if len(rehearsed) == most:
            break
    return rehearsed


@pytest.mark.slow
def test_after_a_grasp_slips_the_next_rehearsed_is_of_another_family(
    snapshot: Callable[[World], np.ndarray],
) -> None:
    """With a grip too weak to lift anything (0.002 N m a finger), every grasp of the can slips in
    its rehearsal: each one rehearsed is of a new family (kind, lean, height), where the
    candidates' own order would have rehearsed the same grip turned about the can next."""
    with World(SceneConfig(seed=1, objects=8)) as world:
        robot = Robot(world, RobotConfig(grip_force=0.002))
        state = snapshot(world)
        rehearsed = _slipping(robot, world.spec(7), round_object=True)
        assert len(rehearsed) >= 3 and len(set(rehearsed)) == len(rehearsed), rehearsed
        # In the candidates' own order the first grip comes turned and flipped many times over.
        spec = world.spec(7)
        first = [
            g.family(round_object=True)
            for g in candidates(world.client, world.bodies[7], spec, FORWARD, GraspConfig())
        ]
        assert first.count(rehearsed[0]) >= 4
        assert np.abs(snapshot(world) - state).max() < 1e-6
        robot.close()


@pytest.mark.slow
def test_a_slipped_grip_of_an_object_in_a_bowl_is_tried_again_turned() -> None:
    """In a bowl the wall stands somewhere else for each turn of a grip (bench --beyond seed 24:
    a ball in a bowl slipped from one grip and was held by another of its family): the block set
    in the big bowl, every grasp slipping, has grips of one family rehearsed more than once."""
    with World(SceneConfig(seed=1, objects=8)) as world:
        x, y, _ = world.object_position(1)  # the 17.8 cm bowl
        body = world.bodies[2]  # the 4.3 cm block
        p.resetBasePositionAndOrientation(body, [x, y, 0.05], [0, 0, 0, 1], world.client)
        world.settle()
        assert world.spec(2).category == "block" and not on_table(world, 2)
        robot = Robot(world, RobotConfig(grip_force=0.002))
        rehearsed = _slipping(robot, world.spec(2), round_object=False, most=4)
        assert len(rehearsed) == 4 and len(set(rehearsed)) < 4, rehearsed
        robot.close()
