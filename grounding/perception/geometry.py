"""Geometry of a frame: depth to camera points, the table plane, footprint outlines and boxes."""

from __future__ import annotations

import math

import numpy as np
import open3d as o3d

from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.perception.config import PerceptionConfig

NO_DEPTH = (
    "objects can only be segmented from a depth image, and this frame has no depth readings: "
    "give the objects' boxes instead (--proposals gt)."
)

# The seed of open3d's RANSAC in fit_table.
_PLANE_SEED = 0


def depth_of(frame: Frame) -> np.ndarray:
    """The frame's (H, W) depth, metres; GroundingError (NO_DEPTH) for an RGB-only frame."""
    if frame.depth is None:
        raise GroundingError(NO_DEPTH)
    return frame.depth


def has_depth(frame: Frame, cfg: PerceptionConfig) -> bool:
    """Whether the frame has a depth image with at least one reading in range."""
    return frame.depth is not None and bool(valid_depth(frame, cfg).any())


def rays(frame: Frame) -> tuple[np.ndarray, np.ndarray]:
    """Per-column x / z (W,) and per-row y / z (H,) float32 of the camera rays through the
    pixels, as OpenCV's pinhole model puts them: x / z = (u - cx) / fx for pixel column u."""
    h, w = frame.rgb.shape[:2]
    fx, fy, cx, cy = frame.K[0, 0], frame.K[1, 1], frame.K[0, 2], frame.K[1, 2]
    return (
        ((np.arange(w) - cx) / fx).astype(np.float32),
        ((np.arange(h) - cy) / fy).astype(np.float32),
    )


def camera_points(frame: Frame, pixel: np.ndarray) -> np.ndarray:
    """Camera-frame points (N, 3) float32 metres of the (N,) flat pixel indices."""
    rx, ry = rays(frame)
    depth = depth_of(frame)
    ys, xs = np.divmod(pixel, depth.shape[1])
    z = depth.ravel()[pixel].astype(np.float32)
    return np.stack([rx[xs] * z, ry[ys] * z, z], axis=1)


def valid_depth(frame: Frame, cfg: PerceptionConfig) -> np.ndarray:
    """(H, W) bool: pixels with a depth reading in range."""
    depth = depth_of(frame)
    return np.isfinite(depth) & (depth > cfg.min_depth) & (depth < cfg.max_depth)


def fit_table(frame: Frame, valid: np.ndarray, cfg: PerceptionConfig) -> np.ndarray:
    """Table plane (4,) float64 in the camera frame, oriented so that n . p + d is the height
    above it (the camera is above). RANSAC on a pixel-grid subsample, refined by least squares."""
    s = cfg.plane_stride
    h, w = valid.shape
    grid = np.zeros((h, w), bool)
    grid[::s, ::s] = valid[::s, ::s]
    sample = camera_points(frame, np.flatnonzero(grid)).astype(np.float64)
    if len(sample) < 100:
        raise GroundingError(
            f"the depth image has only {len(sample)} readings in range "
            f"{cfg.min_depth}..{cfg.max_depth} m at stride {s}: no table plane can be fitted."
        )
    up = frame.T_world_from_camera[:3, :3].T @ np.array([0.0, 0.0, 1.0])
    level = math.cos(math.radians(cfg.plane_max_tilt_deg))
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(sample))
    # RANSAC draws at random: seeded, a frame gives the same plane (and proposals) every time,
    # which on a noisy sensor's table it otherwise would not.
    o3d.utility.random.seed(_PLANE_SEED)
    largest: np.ndarray | None = None
    for _ in range(cfg.plane_attempts):
        if len(cloud.points) < 100:
            break
        model, inliers = cloud.segment_plane(cfg.plane_distance, 3, cfg.plane_iterations)
        plane = _refine(np.asarray(cloud.points)[inliers], np.asarray(model, float))
        if largest is None:
            largest = plane
        if abs(plane[:3] @ up) >= level:
            return plane
        cloud = cloud.select_by_index(inliers, invert=True)
    assert largest is not None
    return largest


def heights(frame: Frame, plane: np.ndarray) -> np.ndarray:
    """(H, W) float32 metres above the plane of every pixel's point (depth 0 gives plane[3])."""
    rx, ry = rays(frame)
    a, b, c, d = (np.float32(v) for v in plane)
    along = (a * rx)[None, :] + (b * ry)[:, None] + c
    return depth_of(frame).astype(np.float32, copy=False) * along + d


def _refine(inliers: np.ndarray, model: np.ndarray) -> np.ndarray:
    """Least-squares plane through (N, 3) inliers, its normal towards the camera (origin)."""
    centre = inliers.mean(axis=0)
    normal = np.linalg.svd(inliers - centre, full_matrices=False)[2][2]
    plane = np.array([*normal, -normal @ centre])
    return plane if plane[3] > 0 else -plane


def to_world(frame: Frame, points: np.ndarray) -> np.ndarray:
    """(N, 3) camera-frame points to world coordinates, float64 metres."""
    T = frame.T_world_from_camera
    p = points.astype(np.float64)
    out = np.empty_like(p)
    # Column by column rather than `p @ R.T`: a (N, 3) by (3, 3) product goes to BLAS, whose
    # threads made it take 13 to 200 ms for a frame's 300k points on a shared 2-core machine.
    for i in range(3):
        out[:, i] = p[:, 0] * T[i, 0] + p[:, 1] * T[i, 1] + p[:, 2] * T[i, 2] + T[i, 3]
    return out


# Directions (half a turn, both ways along each) along which a footprint's extreme points
# are kept: they outline its convex hull to within 1 - cos(pi / 64) = 0.1 % of its size.
_DIRECTIONS = np.linspace(0.0, np.pi, 32, endpoint=False)
_UNITS = np.stack([np.cos(_DIRECTIONS), np.sin(_DIRECTIONS)])
# Rectangle orientations tried for the oriented box: every degree of a quarter turn.
_BOX_ANGLES = np.radians(np.arange(90.0))


def outline(xy: np.ndarray) -> np.ndarray:
    """The points (K, 2), K <= 64, of (N, 2) points that lie furthest along 32 directions both
    ways: a polygon inscribed in their convex hull, much cheaper than the exact hull."""
    if len(xy) <= 64:
        return xy
    along = xy @ _UNITS
    picks = np.unique(np.concatenate([along.argmin(axis=0), along.argmax(axis=0)]))
    return xy[picks]


def span(vertices: np.ndarray) -> float:
    """Largest distance (metres) between (K, 2) points."""
    if len(vertices) < 2:
        return 0.0
    diff = vertices[:, None, :] - vertices[None, :, :]
    return float(np.sqrt((diff**2).sum(axis=2).max()))


def oriented_box(vertices: np.ndarray) -> tuple[float, float, float]:
    """Smallest-area rectangle (to the degree) around (K, 2) points: (dx, dy, yaw), dx >= dy
    metres, yaw radians of the dx side about world z, in [-pi/2, pi/2)."""
    c, s = np.cos(_BOX_ANGLES)[:, None], np.sin(_BOX_ANGLES)[:, None]
    u = vertices[None, :, 0] * c + vertices[None, :, 1] * s
    v = vertices[None, :, 1] * c - vertices[None, :, 0] * s
    du, dv = np.ptp(u, axis=1), np.ptp(v, axis=1)
    k = int(np.argmin(du * dv))
    yaw, dx, dy = float(_BOX_ANGLES[k]), float(du[k]), float(dv[k])
    if dy > dx:
        yaw, dx, dy = yaw + math.pi / 2, dy, dx
    return dx, dy, (yaw + math.pi / 2) % math.pi - math.pi / 2
