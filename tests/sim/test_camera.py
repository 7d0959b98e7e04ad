"""The RGB-D camera: geometry agrees with K, T and depth; ground truth from the masks."""

from __future__ import annotations

import numpy as np
import pybullet as p
import pytest

from sim import CameraConfig, SceneConfig, World, render, scene_record
from sim.camera import unoccluded_pixels


@pytest.fixture(scope="module")
def world():
    with World(SceneConfig(seed=5, objects=15)) as w:
        yield w


def _world_points(frame, v: np.ndarray, u: np.ndarray) -> np.ndarray:
    """(N, 3) world points of pixels (v, u), from depth, K and T_world_from_camera."""
    K, T = frame.K, frame.T_world_from_camera
    z = frame.depth[v, u]
    cam = np.stack([(u + 0.5 - K[0, 2]) / K[0, 0] * z, (v + 0.5 - K[1, 2]) / K[1, 1] * z, z], 1)
    return cam @ T[:3, :3].T + T[:3, 3]


def test_depth_pixels_back_project_onto_the_table_and_into_their_objects(world) -> None:
    frame = render(world)
    v, u = np.nonzero((frame.seg == 0) & ~frame.ignore & (frame.depth > 0))
    table_z = _world_points(frame, v, u)[:, 2]
    assert np.percentile(np.abs(table_z), 99) < 0.002
    for spec in world.specs:
        v, u = np.nonzero(frame.seg == spec.id)
        pos, orn = world.object_pose(spec.id)
        R = np.array(p.getMatrixFromQuaternion(orn.tolist())).reshape(3, 3)
        local = (_world_points(frame, v, u) - pos) @ R
        half = 0.5 * np.array(spec.dims) + 0.003
        if spec.category == "mug":
            local[:, 0] = np.where(local[:, 0] > 0, np.maximum(0, local[:, 0] - 0.03), local[:, 0])
        assert np.all(np.abs(local) <= half), spec


def test_camera_axes_follow_opencv_with_image_right_as_world_plus_y() -> None:
    T = CameraConfig().T_world_from_camera
    assert T[1, 0] > 0.99  # camera x (image right) is world +y
    assert T[2, 1] < 0  # camera y (image down) points down in the world
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3))


def test_focal_length_scales_with_image_size() -> None:
    K = CameraConfig(width=320, height=240).K
    assert K[0, 0] == pytest.approx(262.5) and K[1, 1] == pytest.approx(262.5)
    assert (K[0, 2], K[1, 2]) == (160.0, 120.0)


def test_background_has_no_depth_and_robot_pixels_are_ignored(world) -> None:
    frame = render(world)
    assert frame.depth[0, 0] == 0.0 and frame.seg[0, 0] == 0
    assert frame.ignore.sum() > 500
    assert not np.any(frame.seg[frame.ignore])
    assert 0.6 < float(np.median(frame.depth[frame.depth > 0])) < 1.3


def test_unoccluded_pixels_match_rendering_each_object_alone(world) -> None:
    frame = render(world)
    c = world.client
    others = [*world.bodies.values(), world.robot_body]
    poses = {b: p.getBasePositionAndOrientation(b, physicsClientId=c) for b in others}
    try:
        for spec in world.specs[:6]:
            for b in others:
                if b != world.bodies[spec.id]:
                    p.resetBasePositionAndOrientation(
                        b, [40, 40, -40], [0, 0, 0, 1], physicsClientId=c
                    )
            alone = int(np.count_nonzero(render(world).seg == spec.id))
            for b, (pos, orn) in poses.items():
                p.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)
            assert unoccluded_pixels(world, frame, spec.id) == pytest.approx(alone, rel=0.02)
    finally:
        for b, (pos, orn) in poses.items():
            p.resetBasePositionAndOrientation(b, pos, orn, physicsClientId=c)


def test_scene_record_boxes_cover_visible_pixels_and_occluded_objects_are_partly_visible(
    world,
) -> None:
    frame = render(world)
    record = scene_record(world, frame)
    fractions = [o["visible_fraction"] for o in record["objects"]]
    assert all(0.3 <= f <= 1.0 for f in fractions)
    assert min(fractions) < 0.95, "seed 5 has objects partly hidden behind others"
    for obj in record["objects"]:
        v, u = np.nonzero(frame.seg == obj["id"])
        assert obj["box"] == [u.min(), v.min(), u.max() + 1, v.max() + 1]
