"""Synthetic RGB-D frames for perception tests: boxes on a table, ray-cast in numpy from the
layout camera, so the tests need no simulator (grounding knows nothing of sim)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from grounding.frame import Frame

# The layout camera (sim/layout.py): at (1.15, 0, 0.72) looking at (0.36, 0, 0), 525 px focal
# length at 640x480; here at half size.
EYE = np.array([1.15, 0.0, 0.72])
TARGET = np.array([0.36, 0.0, 0.0])
SIZE = (320, 240)
FOCAL = 262.5


@dataclass(frozen=True)
class Block:
    """A box standing on the table: centre (x, y) metres, size (dx, dy, dz) metres, yaw radians,
    colour RGB 0..255."""

    x: float
    y: float
    size: tuple[float, float, float]
    color: tuple[int, int, int]
    yaw: float = 0.0
    z0: float = 0.0


def camera_pose() -> np.ndarray:
    """T_world_from_camera (4, 4), OpenCV axes: x right (world +y), y down, z forward."""
    z = TARGET - EYE
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, y, z], axis=1)
    T[:3, 3] = EYE
    return T


def render(blocks: list[Block], robot: Block | None = None) -> tuple[Frame, list[np.ndarray]]:
    """Frame of the blocks on a grey table (z = 0) and each block's visible mask (H, W) bool;
    `robot` is drawn too and marked in `ignore`."""
    w, h = SIZE
    K = np.array([[FOCAL, 0, w / 2], [0, FOCAL, h / 2], [0, 0, 1.0]])
    T = camera_pose()
    u, v = np.meshgrid(np.arange(w), np.arange(h))  # OpenCV: integer u, v at pixel centres
    rays_cam = np.stack([(u - K[0, 2]) / FOCAL, (v - K[1, 2]) / FOCAL, np.ones_like(u)], axis=-1)
    rays = rays_cam @ T[:3, :3].T
    t_best = np.where(rays[..., 2] < 0, -EYE[2] / rays[..., 2], np.inf)
    rgb = np.zeros((h, w, 3), np.float64)
    rgb[:] = (150, 150, 140)
    owner = np.full((h, w), -1)
    light = np.array([0.3, 0.2, 1.0]) / np.linalg.norm([0.3, 0.2, 1.0])
    everything = [*blocks, robot] if robot is not None else list(blocks)
    for k, b in enumerate(everything):
        c, s = np.cos(b.yaw), np.sin(b.yaw)
        R = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
        centre = np.array([b.x, b.y, b.z0 + b.size[2] / 2])
        o = (EYE - centre) @ R
        d = rays @ R
        half = np.array(b.size) / 2
        with np.errstate(divide="ignore", invalid="ignore"):
            t1, t2 = (-half - o) / d, (half - o) / d
        t_near = np.nanmax(np.minimum(t1, t2), axis=-1)
        t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
        hit = (t_near <= t_far) & (t_near > 0) & (t_near < t_best)
        face = np.argmax(np.minimum(t1, t2), axis=-1)
        sign = -np.sign(np.take_along_axis(d, face[..., None], -1))
        normal_local = np.zeros((h, w, 3))
        np.put_along_axis(normal_local, face[..., None], sign, -1)
        shade = 0.55 + 0.45 * np.clip(normal_local @ R.T @ light, 0, 1)
        rgb[hit] = np.array(b.color) * shade[hit][:, None]
        t_best = np.where(hit, t_near, t_best)
        owner[hit] = k
    depth = np.where(np.isfinite(t_best), t_best, 0.0).astype(np.float32)
    depth = np.round(depth * 1000) / 1000
    ignore = owner == len(blocks) if robot is not None else None
    frame = Frame(np.clip(rgb, 0, 255).astype(np.uint8), depth, K, T, ignore)
    return frame, [owner == k for k in range(len(blocks))]


@dataclass(frozen=True)
class Synthetic:
    """What the `synthetic` fixture hands a test: the Block type and the renderer."""

    Block: type[Block]
    render: Callable[..., tuple[Frame, list[np.ndarray]]]


@pytest.fixture
def synthetic() -> Synthetic:
    """Block and render, as a fixture (test modules cannot import conftest under importlib)."""
    return Synthetic(Block, render)
