"""The robot skills, checked on the physics: picked objects rise with the fingers on them,
placed ones rest on their target, refused skills leave the arm still, and the `robot` CLI."""

from __future__ import annotations

import json
import math
from dataclasses import replace

import numpy as np
import pybullet as p
import pytest

from app.cli import main
from sim import ObjectSpec, SceneConfig, World, create_body
from sim.grasps import GraspConfig, fits, grasp_kind, top_down_grasps
from sim.mico import HOME, MAX_VELOCITY
from sim.motion import smooth_samples
from sim.objects import DIMS, local_corners
from sim.pick_place import PickPlaceConfig, pick_and_place
from sim.skills import FORWARD, TOP_DOWN, Robot

# (seed, pick id, target id): a bottle and a can from the front, a cup, a box and a ball from
# above; onto a plate, into bowls, onto a box (scenes of 8 objects); a small ball let go low in
# a bowl, the fingers below its rim (opened wide at once, they dragged the bowl 3 cm); a ball
# from the front onto a plate, where backing off the whole way swung the arm into a bowl.
CASES = ((0, 8, 5), (2, 8, 2), (3, 6, 8), (6, 5, 7), (12, 6, 4), (25, 5, 1), (10, 7, 4))


def _footprint_radius(world: World, object_id: int) -> float:
    spec = next(s for s in world.specs if s.id == object_id)
    return 0.5 * max(spec.dims[:2])


@pytest.mark.slow
@pytest.mark.parametrize(("seed", "pick_id", "target_id"), CASES)
def test_pick_lifts_and_place_rests_on_the_target(seed: int, pick_id: int, target_id: int) -> None:
    with World(SceneConfig(seed=seed, objects=8)) as world:
        robot = Robot(world)
        others = [i for i in world.bodies if i not in (pick_id, target_id)]
        before = np.array([world.object_position(i) for i in others])
        z0 = world.object_position(pick_id)[2]

        picked = robot.pick(pick_id)
        assert picked.ok, picked.reason
        assert picked.grasp == robot.grasp_kind(next(s for s in world.specs if s.id == pick_id))
        assert world.object_position(pick_id)[2] - z0 >= 0.05
        touching = p.getContactPoints(
            world.robot_body, world.bodies[pick_id], physicsClientId=world.client
        )
        assert {pt[3] for pt in touching} & robot.arm.finger_links()[0]
        assert {pt[3] for pt in touching} & robot.arm.finger_links()[1]

        placed = robot.place(target_id)
        assert placed.ok, placed.reason
        held = np.array(world.object_position(pick_id))
        target = np.array(world.object_position(target_id))
        assert np.linalg.norm(held[:2] - target[:2]) <= _footprint_radius(world, target_id)
        assert held[2] > target[2] - 0.5 * next(s for s in world.specs if s.id == target_id).dims[2]
        assert not p.getContactPoints(
            world.robot_body, world.bodies[pick_id], physicsClientId=world.client
        )
        after = np.array([world.object_position(i) for i in others])
        assert np.max(np.linalg.norm(after - before, axis=1)) < 0.02  # nothing else knocked
        robot.close()


@pytest.mark.slow
def test_a_box_whose_narrow_side_is_just_missed_is_taken_across_it_opened_wider() -> None:
    """Scene 19: the open fingers of the grasp across the blue box's narrow side would touch its
    edge 1 mm in (the IK's error eats the 12 mm margin), and the box was taken across its long
    side, by its top edges, hung 25 deg askew and fell on the way. Opened 20 mm a side, the
    narrow-side grasp is planned, and the box hangs level."""
    with World(SceneConfig(seed=19, objects=8)) as world:
        robot = Robot(world)
        assert robot.pick(1).ok
        up = np.array(p.getMatrixFromQuaternion(world.object_pose(1)[1].tolist()))[8]
        assert math.degrees(math.acos(min(1.0, abs(up)))) < 5.0
        robot.close()


def test_a_grasp_opens_wider_only_where_the_fingers_reach() -> None:
    spec = ObjectSpec(1, "box", "red", "medium", 0.3, 0.0, 0.0, (0.115, 0.078, 0.066))
    narrow, *_ = top_down_grasps(spec, np.array([0.3, 0.0, 0.033]), 0.0, GraspConfig())
    assert narrow.width == pytest.approx(0.078)
    wider = narrow.opened_wider(0.02)
    assert wider is not None and wider.preshape < narrow.preshape
    assert np.array_equal(wider.position, narrow.position)
    assert narrow.opened_wider(0.06) is None  # 0.198 m: beyond the open fingers
    assert replace(narrow, width=0.0).opened_wider(0.02) is None  # rims, forward grasps


def test_an_objects_own_box_holds_it_as_its_world_box_does_when_upright() -> None:
    for category, dims in DIMS.items():
        spec = ObjectSpec(1, category, "red", "medium", 0.3, 0.0, 0.0, dims[1])
        with World(SceneConfig(seed=0, objects=1)) as world:
            body = create_body(world.client, spec)
            lo, hi = (np.array(v) for v in p.getAABB(body, physicsClientId=world.client))
            centre = np.array(
                p.getBasePositionAndOrientation(body, physicsClientId=world.client)[0]
            )
            own = local_corners(spec) + centre
            # pybullet pads each AABB by its collision margin; the own box holds the shape.
            assert np.all(own.min(axis=0) <= lo + 0.003) and np.all(own.max(axis=0) >= hi - 0.003)
            if category != "plate":  # a plate's collision shape leaves its rim out
                assert np.all(own.min(axis=0) >= lo - 0.003)
                assert np.all(own.max(axis=0) <= hi + 0.003)


@pytest.mark.parametrize(
    ("category", "dims", "kind"),
    [
        ("bottle", (0.065, 0.065, 0.21), FORWARD),
        ("can", (0.066, 0.066, 0.122), FORWARD),
        ("cup", (0.072, 0.072, 0.09), FORWARD),
        ("bowl", (0.14, 0.14, 0.058), TOP_DOWN),  # too wide
        ("box", (0.12, 0.08, 0.065), TOP_DOWN),  # too short
        ("ball", (0.066, 0.066, 0.066), TOP_DOWN),
        ("block", (0.045, 0.045, 0.045), TOP_DOWN),
    ],
)
def test_grasp_rule_is_the_papers(category: str, dims: tuple, kind: str) -> None:
    """Too wide or too short for the gripper: top-down; else forward (seed-paper.tex)."""
    spec = ObjectSpec(1, category, "red", "medium", 0.3, 0.0, 0.0, dims)
    assert grasp_kind(spec, GraspConfig()) == kind
    assert fits(spec, kind, GraspConfig())


def test_plates_fit_no_grasp() -> None:
    plate = ObjectSpec(1, "plate", "red", "medium", 0.3, 0.0, 0.0, (0.19, 0.19, 0.019))
    assert not any(fits(plate, kind, GraspConfig()) for kind in (FORWARD, TOP_DOWN))


def test_the_cases_cover_both_grasps() -> None:
    kinds = set()
    for seed, pick_id, _ in CASES:
        with World(SceneConfig(seed=seed, objects=8)) as world:
            robot = Robot(world)
            kinds.add(robot.grasp_kind(next(s for s in world.specs if s.id == pick_id)))
            robot.close()
    assert kinds == {FORWARD, TOP_DOWN}


def test_trajectories_keep_to_the_velocity_limits() -> None:
    """Joint speeds stay within reference/mico.md §2 (36, 48 deg/s); paths start and end still."""
    rng = np.random.default_rng(1)
    path = rng.uniform(-2.0, 2.0, (5, 6))
    dt = 1.0 / 240.0
    samples = smooth_samples(path, MAX_VELOCITY, dt)
    speed = np.abs(np.diff(samples, axis=0)) / dt
    assert np.all(speed <= MAX_VELOCITY * 1.001)
    assert np.allclose(samples[0], path[0]) and np.allclose(samples[-1], path[-1])
    assert np.all(speed[0] < 0.01) and np.all(speed[-1] < 0.01)
    assert speed.max(axis=0).max() > 0.9 * MAX_VELOCITY.min()  # and not needlessly slow


def _still(robot: Robot, q_before: np.ndarray) -> bool:
    return bool(np.array_equal(robot.arm.q(), q_before)) and robot.arm.steps == 0


def test_unknown_object_is_refused_and_the_arm_stays() -> None:
    with World(SceneConfig(seed=1, objects=4)) as world:
        robot = Robot(world)
        q = robot.arm.q()
        result = robot.pick(9)
        assert not result.ok and result.grasp is None
        assert "no object 9" in (result.reason or "")
        assert _still(robot, q)
        robot.close()


def test_unreachable_object_is_refused_and_the_arm_stays() -> None:
    with World(SceneConfig(seed=1, objects=4)) as world:
        body = world.bodies[2]
        _, orn = p.getBasePositionAndOrientation(body, physicsClientId=world.client)
        z = world.object_position(2)[2]
        p.resetBasePositionAndOrientation(body, (0.85, 0.35, z), orn, physicsClientId=world.client)
        robot = Robot(world)
        q = robot.arm.q()
        result = robot.pick(2)
        assert not result.ok
        assert "reach" in (result.reason or "")
        assert _still(robot, q)
        robot.close()


def test_plate_is_too_flat_to_pick() -> None:
    with World(SceneConfig(seed=0, objects=8)) as world:
        assert next(s for s in world.specs if s.id == 1).category == "plate"
        robot = Robot(world)
        q = robot.arm.q()
        result = robot.pick(1)
        assert not result.ok and "too flat" in (result.reason or "")
        assert _still(robot, q)
        robot.close()


def test_place_without_holding_is_refused() -> None:
    with World(SceneConfig(seed=2, objects=8)) as world:
        robot = Robot(world)
        result = robot.place(2)
        assert not result.ok and result.reason == "not holding anything"
        assert robot.arm.steps == 0
        robot.close()


def test_pick_at_takes_the_object_nearest_the_point() -> None:
    with World(SceneConfig(seed=2, objects=8)) as world:
        robot = Robot(world)
        x, y, z = world.object_position(4)
        assert robot.object_near((x + 0.01, y - 0.01, z)) == 4
        assert robot.object_near((0.9, 0.7, 0.0)) is None
        result = robot.pick_at((x + 0.01, y - 0.01, z))
        assert result.ok and result.object_id == 4
        robot.close()


def test_point_at_hovers_over_the_object_then_home_returns() -> None:
    with World(SceneConfig(seed=2, objects=8)) as world:
        robot = Robot(world)
        before = {i: world.object_position(i) for i in world.bodies}
        assert robot.point_at(3).ok
        pos, orn = robot.arm.ee_pose()
        approach = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)[:, 2]
        target = np.array(world.object_position(3))
        # The approach axis (gripper pointing) passes within 2 cm of the object, from above.
        t = float(np.dot(target - pos, approach))
        assert t > 0.1 and approach[2] < -math.cos(math.radians(40))
        assert np.linalg.norm(pos + t * approach - target) < 0.02
        assert robot.home().ok
        assert np.max(np.abs(robot.arm.q() - HOME)) < 0.02  # P-control sags a little
        after = {i: world.object_position(i) for i in world.bodies}
        assert all(np.allclose(before[i], after[i], atol=0.005) for i in before)
        robot.close()


def test_pick_and_place_reports_the_contract_dict() -> None:
    result = pick_and_place(PickPlaceConfig(SceneConfig(seed=2, objects=8), pick=8, place=2))
    assert set(result) == {"pick", "place", "final"}
    assert set(result["pick"]) == {"ok", "grasp", "reason"}
    assert result["pick"]["ok"] and result["pick"]["grasp"] in (FORWARD, TOP_DOWN)
    assert set(result["place"]) == {"ok", "reason"}
    assert [o["id"] for o in result["final"]] == list(range(1, 9))
    assert all(len(o["position"]) == 3 for o in result["final"])


def test_robot_cli_prints_json_and_rejects_unknown_ids(capsys: pytest.CaptureFixture) -> None:
    assert main(["robot", "--seed", "1", "--objects", "3", "--pick", "3", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["place"] is None and set(out["pick"]) == {"ok", "grasp", "reason"}
    assert main(["robot", "--seed", "1", "--objects", "3", "--pick", "4"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--pick 4" in err
