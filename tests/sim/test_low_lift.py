"""A lift that cannot go the whole way: far out, a level hand over an object lifts it as high as
the arm reaches holding the hand so (at least 1 cm above what counts as lifted), and such grasps
are rehearsed after every grasp that lifts the whole way (sim.pick, sim.skills)."""

from __future__ import annotations

from functools import partial

import numpy as np
import pytest

from sim import SceneConfig, World
from sim.grasps import TOP_DOWN, candidates
from sim.pick import LOW_LIFT, PickPlan, Reach, plan_pick
from sim.skills import Robot

# Dev seed 134's small can, half a metre out, its forward grasps blocked by a mug: level grips
# lift it 6-7 cm, not 12; only leaning ones lift it the whole way, and those slip.
SEED, CAN = 134, 8


def _reach(robot: Robot) -> Reach:
    cfg = robot.config
    return Reach(cfg.approach_distance, cfg.lift_height, cfg.min_lift)


def test_a_level_grip_far_out_lifts_as_high_as_the_arm_reaches() -> None:
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        robot = Robot(world)
        spec = world.spec(CAN)
        grasps = candidates(world.client, world.bodies[CAN], spec, TOP_DOWN, robot.config.grasp)
        level = next(g for g in grasps if g.approach[2] < -0.999)
        args = (world, robot.quiet_arm, robot.kin, robot.transit, _reach(robot), CAN)
        plan = plan_pick(*args, level)
        assert isinstance(plan, PickPlan), plan
        assert plan.low
        rise = robot.kin.fk(plan.lift[-1])[0][2] - level.position[2]
        assert robot.config.min_lift + LOW_LIFT <= rise < robot.config.lift_height - LOW_LIFT
        # The straight line the whole way up is what the arm cannot do.
        top = level.position + np.array([0.0, 0.0, robot.config.lift_height])
        assert robot.quiet_arm.line(plan.lift[0], level.position, top, level.orientation) is None
        robot.close()


@pytest.mark.slow
def test_the_far_can_is_picked_by_a_level_grip_after_the_grips_that_lift_higher() -> None:
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        robot = Robot(world)
        z0 = world.object_position(CAN)[2]
        result = robot.pick(CAN)
        assert result.ok, result.reason
        assert result.rehearsals > 1  # the leaning grips were tried first
        assert robot.holding == CAN
        assert world.object_position(CAN)[2] - z0 >= robot.config.min_lift
        assert robot._held_family is not None
        assert robot._held_family[:2] == (TOP_DOWN, 0)  # held by a level hand, lean 0 deg
        robot.close()


@pytest.mark.slow
def test_the_grasps_lifting_only_part_of_the_way_are_rehearsed_after_every_other() -> None:
    """The pick's plans for the far can in their order: every grasp that lifts it the whole way
    comes before every grasp that lifts it only part of the way, and there are both."""
    with World(SceneConfig(seed=SEED, objects=8)) as world:
        robot = Robot(world)
        plans = [a for a in robot._pick_plans(world.spec(CAN)) if isinstance(a, partial)]
        low = [attempt.args[2].low for attempt in plans]
        assert any(low) and not all(low)
        assert low == sorted(low)  # False (lifts the whole way) before True
        robot.close()
