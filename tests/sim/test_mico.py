"""The MICO URDF, its forward and inverse kinematics, finger geometry and the HOME pose."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pybullet as p
import pytest

from sim import SceneConfig, World, render, scene_record
from sim.mico import (
    ARM_JOINT_NAMES,
    HOME,
    LOWER,
    UPPER,
    URDF_PATH,
    Kinematics,
    finger_for_width,
    load_mico,
    max_finger_width,
    mico_joints,
    orientation_error,
)

# Test vectors of reference/mico.md §4: joint angles (rad), EE position (m), quaternion (x y z w).
VECTORS = {
    "zero": ((0, 0, 0, 0, 0, 0), (0, 0.0671, 0.3969), (0, 0, -0.7071, 0.7071)),
    "candle": ((0, math.pi, math.pi, 0, 0, 0), (0, 0.0671, 0.9769), (0, 0, -0.7071, 0.7071)),
    "gazebo spawn": (
        (0, 2.9, 1.3, -2.07, 1.4, 0),
        (-0.2143, -0.2293, 0.5026),
        (0.4650, -0.4927, 0.3020, 0.6707),
    ),
    "moveit home": (
        (4.80469, 2.92482, 1.002, 4.20319, 1.4458, 1.3233),
        (0.2149, -0.2034, 0.4188),
        (0.6443, 0.3207, 0.4235, 0.5502),
    ),
}


@pytest.fixture(scope="module")
def kin() -> Kinematics:
    k = Kinematics()
    yield k
    k.close()


@pytest.mark.parametrize("name", list(VECTORS))
def test_fk_matches_reference_test_vectors(kin: Kinematics, name: str) -> None:
    q, position, quaternion = VECTORS[name]
    pos, orn = kin.fk(np.array(q))
    assert np.linalg.norm(pos - np.array(position)) < 5e-4
    assert orientation_error(orn, np.array(quaternion)) < 2e-3


def test_urdf_joint_limits_are_the_real_arms() -> None:
    """J2 50-310 deg, J3 35-325 deg, fingers 0-1.51 / 0-2.0 rad (reference/mico.md §2)."""
    joints = {j.get("name"): j for j in ET.parse(URDF_PATH).getroot().iter("joint")}
    limit = {n: joints[n].find("limit") for n in joints if joints[n].find("limit") is not None}
    assert math.degrees(float(limit["m1n6s200_joint_2"].get("lower"))) == pytest.approx(
        50, abs=0.01
    )
    assert math.degrees(float(limit["m1n6s200_joint_2"].get("upper"))) == pytest.approx(
        310, abs=0.01
    )
    assert math.degrees(float(limit["m1n6s200_joint_3"].get("lower"))) == pytest.approx(
        35, abs=0.01
    )
    assert math.degrees(float(limit["m1n6s200_joint_3"].get("upper"))) == pytest.approx(
        325, abs=0.01
    )
    for finger in ("1", "2"):
        assert float(limit[f"m1n6s200_joint_finger_{finger}"].get("upper")) == 1.51
        assert float(limit[f"m1n6s200_joint_finger_tip_{finger}"].get("upper")) == 2.0
    assert [joints[n].get("type") for n in ARM_JOINT_NAMES] == [
        "continuous", "revolute", "revolute", "continuous", "continuous", "continuous",
    ]  # fmt: skip


def test_ik_reaches_poses_of_random_configurations(kin: Kinematics) -> None:
    rng = np.random.default_rng(0)
    reached = 0
    for _ in range(10):
        q = rng.uniform(LOWER, UPPER)
        q[[0, 3, 4, 5]] = rng.uniform(-math.pi, math.pi, 4)
        pos, orn = kin.fk(q)
        if pos[2] < 0.05:
            continue
        sol = kin.ik(pos, orn, seed=HOME)
        if sol is None:
            continue
        reached += 1
        assert np.all(sol >= LOWER) and np.all(sol <= UPPER)
        got_pos, got_orn = kin.fk(sol)
        assert np.linalg.norm(got_pos - pos) < 0.01
        assert orientation_error(got_orn, orn) < math.radians(3)
    assert reached >= 7


def test_ik_reports_an_unreachable_pose(kin: Kinematics) -> None:
    assert kin.ik(np.array([1.2, 0.0, 0.1]), np.array([0.0, 1.0, 0.0, 0.0])) is None


def test_ik_solves_a_top_down_grasp_in_the_workspace(kin: Kinematics) -> None:
    down = np.array([0.7071068, 0.7071068, 0.0, 0.0])  # EE z = -world z, EE x = world y
    for x, y in ((0.3, 0.0), (0.25, 0.25), (0.4, -0.2)):
        sol = kin.ik(np.array([x, y, 0.1]), down)
        assert sol is not None
        pos, orn = kin.fk(sol)
        assert np.linalg.norm(pos - (x, y, 0.1)) < 0.01


def test_finger_for_width_puts_the_pads_that_far_apart() -> None:
    client = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(URDF_PATH), useFixedBase=True, physicsClientId=client)
        joints = mico_joints(client, body)
        for width in (0.03, 0.06, 0.09, 0.15):
            q, depth = finger_for_width(width)
            for j in joints.fingers:
                p.resetJointState(body, j, q, physicsClientId=client)
            tips = []
            for j in joints.tips:
                state = p.getLinkState(
                    body, j, computeForwardKinematics=True, physicsClientId=client
                )
                R = np.array(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)
                # The pad point 0.078 m from the pivot: 0.034 m along the distal link, inner face.
                tips.append(np.array(state[4]) + R @ np.array([0.034, 0.0055, 0.0]))
            assert np.linalg.norm(tips[0] - tips[1]) == pytest.approx(width, abs=0.003)
    finally:
        p.disconnect(client)
    assert 0.17 < max_finger_width() < 0.2  # the URDF envelope, about 0.21 m at the very tips


def test_load_mico_stands_at_the_origin_in_home() -> None:
    client = p.connect(p.DIRECT)
    try:
        body = load_mico(client)
        joints = mico_joints(client, body)
        # The base link's frame is at the origin: joint 1 sits 0.15675 m above it (KR xacro).
        shoulder = p.getLinkState(body, joints.arm[0], physicsClientId=client)
        assert np.allclose(shoulder[4], (0.0, 0.0, 0.15675), atol=1e-6)
        q = [p.getJointState(body, j, physicsClientId=client)[0] for j in joints.arm]
        assert np.allclose(q, HOME)
        links = p.getLinkStates(body, list(range(p.getNumJoints(body, physicsClientId=client))),
                                physicsClientId=client)  # fmt: skip
        xyz = np.array([s[4] for s in links])
        assert xyz[:, 0].max() < 0.01  # behind the base: nothing between camera and workspace
        assert xyz[2:, 2].min() > 0.5  # and up: elbow, wrist and hand
    finally:
        p.disconnect(client)


def test_home_pose_hides_nothing_from_the_camera() -> None:
    cfg = SceneConfig(seed=4, objects=8)
    fractions = []
    for robot in (True, False):
        with World(cfg, robot=robot) as world:
            record = scene_record(world, render(world))
            fractions.append({o["id"]: o["visible_fraction"] for o in record["objects"]})
    assert fractions[0] == fractions[1]
