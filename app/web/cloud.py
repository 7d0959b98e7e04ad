"""The camera's coloured point cloud in world coordinates, for the browser view.

Back-projects an RGB-D frame (OpenCV camera axes: x right, y down, z forward) through K and
`T_world_from_camera`, drops pixels without depth and the robot's own pixels, and subsamples.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np


class RGBDFrame(Protocol):
    """What the cloud needs of a frame: `sim.camera.RenderedFrame` and `grounding.Frame` both fit.

    rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = none; K (3, 3);
    T_world_from_camera (4, 4), OpenCV camera axes; ignore (H, W) bool robot pixels, or None.
    """

    @property
    def rgb(self) -> np.ndarray: ...
    @property
    def depth(self) -> np.ndarray: ...
    @property
    def K(self) -> np.ndarray: ...
    @property
    def T_world_from_camera(self) -> np.ndarray: ...
    @property
    def ignore(self) -> np.ndarray | None: ...


def world_cloud(frame: RGBDFrame, max_points: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(points (N, 3) float32 metres in world, colours (N, 3) uint8), N <= max_points.

    Pixels with no depth reading or marked in `ignore` are left out (the arm is drawn from its
    URDF instead); a fixed-seed random subset keeps N bounded and the same frame gives the same
    cloud.
    """
    keep = frame.depth > 0
    if frame.ignore is not None:
        keep &= ~frame.ignore
    v, u = np.nonzero(keep)
    if len(u) > max_points:
        pick = np.sort(np.random.default_rng(seed).choice(len(u), max_points, replace=False))
        v, u = v[pick], u[pick]
    z = frame.depth[v, u].astype(np.float64)
    K = np.asarray(frame.K, dtype=np.float64)
    x = (u - K[0, 2]) / K[0, 0] * z
    y = (v - K[1, 2]) / K[1, 1] * z
    T = np.asarray(frame.T_world_from_camera, dtype=np.float64)
    camera = np.stack([x, y, z], axis=1)
    world = camera @ T[:3, :3].T + T[:3, 3]
    return world.astype(np.float32), np.ascontiguousarray(frame.rgb[v, u], dtype=np.uint8)
