"""Picks low and far out, and the way home from a hand left touching what it let go of: top-down
grasps tried once more with the pads near the top (sim.grasps.TOP_PINCH), and Transit.home rising
off a block just put on a box (seed 22 of the set bench: the next pick found every way blocked)."""

from __future__ import annotations

import numpy as np
import pytest

from sim import ObjectSpec, Robot, SceneConfig, World
from sim.grasps import TOP_DOWN, TOP_PINCH, GraspConfig, top_down_grasps
from sim.mico import HOME

BLOCK = ObjectSpec(1, "block", "white", "small", 0.33, 0.40, 0.0, (0.035, 0.035, 0.035))
BALL = ObjectSpec(2, "ball", "white", "small", 0.33, 0.40, 0.0, (0.045, 0.045, 0.045))


def test_short_objects_get_grips_near_their_top_after_all_others() -> None:
    pos = np.array([BLOCK.x, BLOCK.y, 0.5 * BLOCK.dims[2]])
    grasps = top_down_grasps(BLOCK, pos, 0.0, GraspConfig())
    assert grasps and all(g.kind == TOP_DOWN for g in grasps)
    heights = [float(g.position[2]) for g in grasps]
    half = len(grasps) // 2
    # The second half repeats the first, each pose higher by the difference of the two grips.
    rise = BLOCK.dims[2] - TOP_PINCH - 0.5 * BLOCK.dims[2]
    assert np.allclose(np.subtract(heights[half:], heights[:half]), rise, atol=1e-9)
    # A ball is held across its middle only: no second, higher set.
    ball = top_down_grasps(BALL, np.array([BALL.x, BALL.y, 0.5 * BALL.dims[2]]), 0.0, GraspConfig())
    straight = [g for g in ball if g.approach[2] < -0.999]
    assert straight and np.ptp([g.position[2] for g in straight]) < 1e-9


@pytest.mark.slow
def test_the_arm_goes_home_off_a_block_it_put_on_a_box_and_picks_the_next() -> None:
    with World(SceneConfig(seed=22, objects=8)) as world:
        robot = Robot(world)
        try:
            assert world.spec(5).category == "block" and world.spec(7).category == "box"
            assert robot.pick(5).ok and robot.place(7).ok
            assert np.allclose(robot.arm.q(), HOME, atol=0.05)
            assert robot.pick(6).ok
        finally:
            robot.close()
