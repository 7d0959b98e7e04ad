"""A box or block taken from above by a leaning hand: the hand leans along the faces its pads close
on, so both pads lie flat on them (sim.grasps), and a grip by the top edge alone is a flaw for
which another grasp is rehearsed first (sim.grip)."""

from __future__ import annotations

import math

import numpy as np
import pybullet as p
import pytest

from sim import ObjectSpec, SceneConfig, World
from sim.grasps import Grasp, GraspConfig, top_down_grasps
from sim.grip import EDGE_ONLY, hold_flaw
from sim.skills import Robot
from sim.support import check_support, poses


def test_a_leaning_hand_closes_level_on_a_turned_block() -> None:
    # A 4.5 cm block half a metre out, turned 25 degrees off the line from the robot (seed 55's
    # block 3 stands so). Leant straight away from the robot, the fingers closed 8-17 degrees
    # off level and only the higher pad's tip met the block, on its top edge.
    block = ObjectSpec(3, "block", "black", "small", 0.413, -0.307, 2.94, (0.045, 0.045, 0.045))
    pos = np.array([block.x, block.y, 0.0225])
    grasps = top_down_grasps(block, pos, block.yaw, GraspConfig())
    away = math.atan2(block.y, block.x)
    radial = np.array([math.cos(away), math.sin(away)])

    def sideways(g: Grasp) -> bool:  # closes within 45 degrees of across the line from the robot
        x = _closing(g)[:2]
        return abs(float(x @ radial)) / float(np.linalg.norm(x)) < math.cos(math.radians(45))

    across = [g for g in grasps if g.approach[2] > -0.999 and sideways(g)]
    assert across
    for g in across:
        assert abs(float(_closing(g)[2])) < 1e-6  # the pads close level
        lean = math.atan2(g.approach[1], g.approach[0])
        assert abs(math.remainder(lean - away, 2 * math.pi)) <= math.radians(45) + 1e-9


def _closing(grasp: Grasp) -> np.ndarray:
    """The direction (3,) the fingers close along: the grasp frame's x axis."""
    return np.array(p.getMatrixFromQuaternion(grasp.orientation.tolist())).reshape(3, 3)[:, 0]


def _edge_depths(world: World, robot: Robot, held: int) -> list[float]:
    """m below the held object's top of each finger's deepest contact."""
    pos, orn = world.object_pose(held)
    up = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 2]
    top = 0.5 * world.spec(held).dims[2]
    points = p.getContactPoints(robot.arm.body, world.bodies[held], physicsClientId=world.client)
    return [
        max(top - float((np.array(pt[6]) - pos) @ up) for pt in points if pt[3] in links)
        for links in robot.arm.finger_links()
    ]


@pytest.mark.slow
def test_a_far_block_is_held_flat_and_goes_onto_a_plate_beside_another() -> None:
    # Seed 55 (bench --beyond sets): the black blocks 1 (5.4 cm) and 3 (4.5 cm) onto the black
    # plate 7. Block 3, half a metre out, is taken by a leaning hand; leant across its faces,
    # every grasp held it by the top edge and it fell out on the way to the plate in every
    # rehearsal ("it fell onto the table").
    with World(SceneConfig(seed=55, objects=8)) as world:
        robot = Robot(world)
        assert {world.spec(i).category for i in (1, 3)} == {"block"}
        assert world.spec(7).category == "plate"
        before = poses(world)
        assert robot.pick(1).ok and robot.place(7, after=[3]).ok
        picked = robot.pick(3)
        assert picked.ok, picked.reason
        assert hold_flaw(world, robot.arm, 3) is None
        assert min(_edge_depths(world, robot, 3)) > EDGE_ONLY
        placed = robot.place(7)
        assert placed.ok, placed.reason
        robot.close()
        for held in (1, 3):
            verdict = check_support(world, held, 7, before)
            assert verdict.ok, verdict.reason
