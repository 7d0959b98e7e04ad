"""The way in to a grasp keeps 1 mm from the table's top, not the arm's clearance from objects
(sim.pick): the table is flat and where the plan has it."""

from __future__ import annotations

import pybullet as p
import pytest

from sim import SceneConfig, World
from sim.grasps import rim_grasps
from sim.pick import TABLE_CLEARANCE, PickPlan, Reach, plan_pick
from sim.skills import Robot

# Dev seed 24 of 10 objects: a 4.3 cm bowl whose rim grasps (leaning 33 degrees along its wall)
# pass the outer finger's tip 2.4-3.9 mm over the table; each was "blocked by the table".
SEED, OBJECTS, BOWL = 24, 10, 6


@pytest.mark.slow
def test_a_shallow_bowl_is_taken_by_its_rim_with_a_finger_tip_just_over_the_table() -> None:
    with World(SceneConfig(seed=SEED, objects=OBJECTS)) as world:
        robot = Robot(world)
        cfg = robot.config
        reach = Reach(cfg.approach_distance, cfg.lift_height, cfg.min_lift)
        body = world.bodies[BOWL]
        pos, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
        args = (world, robot.quiet_arm, robot.kin, robot.transit, reach, BOWL)
        planned = [
            (grasp, plan)
            for grasp in rim_grasps(world.client, body, world.spec(BOWL), pos, orn)
            if isinstance(plan := plan_pick(*args, grasp), PickPlan)
        ]
        assert planned  # before the rule: none, each blocked by the table or a bottle or can
        grasp, plan = planned[0]
        # Its tip comes nearer the table than the arm's clearance, never nearer than 1 mm.
        arm = robot.quiet_arm
        table = [world.table_body]
        hand = (grasp.preshape, 0.0)
        assert arm.first_collision(plan.approach[-1:], table, fingers=hand) is not None
        assert arm.first_collision(plan.approach, table, None, TABLE_CLEARANCE, hand) is None
        picked = robot.pick(BOWL)
        assert picked.ok and not picked.knocked, picked.reason
        assert robot.holding == BOWL
        robot.close()
