"""The pixels above the table cut into parts (connected components on the image grid with depth
and colour edges), parts of one object merged, and the parts that look like objects kept."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from grounding.frame import Frame
from grounding.perception import geometry
from grounding.perception.config import PerceptionConfig

# Samples per part for the point-to-point gap between parts.
_GAP_SAMPLES = 300
# A pixel hides another when its depth is smaller by more than this (metres).
_NEARER = 0.01


@dataclass
class Cloud:
    """The above-table pixels of a frame, flat (N of them, raster order): pixel (N,) int64 flat
    index into (H, W); world (N, 3) float64 metres; height (N,) float32 metres above the table;
    chroma (N, 3) float32 rgb / (r + g + b + 15); brightness (N,) float32 r + g + b + 15;
    area (N,) float32 square metres a pixel covers face-on at its depth.
    depth (H, W) float32 metres, valid (H, W) bool and ignore (H, W) bool (the robot's pixels)
    cover the whole image."""

    shape: tuple[int, int]
    pixel: np.ndarray
    world: np.ndarray
    height: np.ndarray
    chroma: np.ndarray
    brightness: np.ndarray
    area: np.ndarray
    depth: np.ndarray
    valid: np.ndarray
    ignore: np.ndarray


def above_table(frame: Frame, cfg: PerceptionConfig) -> Cloud:
    """Fit the table and gather the valid, not ignored pixels above it."""
    valid = geometry.valid_depth(frame, cfg)
    height = geometry.heights(frame, geometry.fit_table(frame, valid, cfg))
    ignore = np.zeros(valid.shape, bool) if frame.ignore is None else frame.ignore.astype(bool)
    above = valid & (height > cfg.min_height) & ~ignore
    pixel = np.flatnonzero(above)
    rgb = frame.rgb.reshape(-1, 3)[pixel].astype(np.float32)
    brightness = rgb.sum(axis=1) + np.float32(15.0)
    points = geometry.camera_points(frame, pixel)
    z = points[:, 2]
    return Cloud(
        shape=valid.shape,
        pixel=pixel,
        world=geometry.to_world(frame, points),
        height=height.ravel()[pixel],
        chroma=rgb / brightness[:, None],
        brightness=brightness,
        area=z * z / np.float32(frame.K[0, 0] * frame.K[1, 1]),
        depth=geometry.depth_of(frame).astype(np.float32, copy=False),
        valid=valid,
        ignore=ignore,
    )


def components(cloud: Cloud, cfg: PerceptionConfig) -> list[np.ndarray]:
    """Connected components of the cloud on the 4-neighbour grid, cut where depth jumps or colour
    changes; each as (M,) int64 indices into the cloud, at least min_fragment of them."""
    h, w = cloud.shape
    n = len(cloud.pixel)
    index = np.full(h * w, -1, np.int32)
    index[cloud.pixel] = np.arange(n)
    depth = cloud.depth.ravel()[cloud.pixel]
    rows, cols = [], []
    for step, edge in ((1, cloud.pixel % w != w - 1), (w, cloud.pixel < (h - 1) * w)):
        a = np.flatnonzero(edge)
        b = index[cloud.pixel[a] + step]
        a, b = a[b >= 0], b[b >= 0]
        za, zb = depth[a], depth[b]
        ok = np.abs(za - zb) < cfg.depth_jump + cfg.depth_jump_per_m * np.minimum(za, zb)
        ok &= np.abs(cloud.chroma[a] - cloud.chroma[b]).sum(axis=1) < cfg.color_jump
        ratio = cloud.brightness[a] / cloud.brightness[b]
        ok &= (ratio < cfg.brightness_jump) & (ratio * cfg.brightness_jump > 1.0)
        rows.append(a[ok])
        cols.append(b[ok])
    i, j = np.concatenate(rows), np.concatenate(cols)
    graph = coo_matrix((np.ones(len(i), np.int8), (i, j)), shape=(n, n))
    _, label = connected_components(graph, directed=False)
    order = np.argsort(label, kind="stable")
    starts = np.flatnonzero(np.diff(label[order], prepend=-1))
    return [part for part in np.split(order, starts[1:]) if len(part) >= cfg.min_fragment]


@dataclass
class Part:
    """Some of the cloud: members (M,) indices; mean chroma (3,) and brightness; image box
    (x1, y1, x2, y2) pixels; footprint outline (K, 2) world xy metres and its span; top metres
    above the table; a sample (S,) of its members, for gaps between parts."""

    members: np.ndarray
    chroma: np.ndarray
    brightness: float
    box: tuple[int, int, int, int]
    outline: np.ndarray
    span: float
    top: float
    sample: np.ndarray


def make_part(cloud: Cloud, members: np.ndarray) -> Part:
    """A part's summary, from its member indices."""
    w = cloud.shape[1]
    ys, xs = np.divmod(cloud.pixel[members], w)
    sample = members[:: max(1, len(members) // _GAP_SAMPLES)]
    vertices = geometry.outline(cloud.world[sample, :2])
    return Part(
        members=members,
        chroma=cloud.chroma[members].mean(axis=0),
        brightness=float(cloud.brightness[members].mean()),
        box=(int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1),
        outline=vertices,
        span=geometry.span(vertices),
        top=float(cloud.height[members].max()),
        sample=sample,
    )


def _alike(a: Part, b: Part, cfg: PerceptionConfig) -> bool:
    """Same colour: mean chromaticities and brightness close."""
    ratio = a.brightness / b.brightness
    return bool(
        np.abs(a.chroma - b.chroma).sum() < cfg.merge_color
        and 1.0 / cfg.brightness_jump < ratio < cfg.brightness_jump
    )


def _gap(cloud: Cloud, a: Part, b: Part) -> tuple[float, int, int]:
    """Smallest distance (metres) between the parts' sampled points, and that pair's indices."""
    dist, nearest = cKDTree(cloud.world[b.sample]).query(cloud.world[a.sample])
    i = int(np.argmin(dist))
    return float(dist[i]), int(a.sample[i]), int(b.sample[nearest[i]])


def _joint_span(a: Part, b: Part) -> float:
    return geometry.span(geometry.outline(np.vstack([a.outline, b.outline])))


def _touching(cloud: Cloud, a: Part, b: Part, cfg: PerceptionConfig) -> float | None:
    """The gap (metres) between two pieces of one object that meet (a cup and its inside, a mug
    and its handle), or None when they look like two objects."""
    near = 2
    if (
        a.box[0] > b.box[2] + near
        or b.box[0] > a.box[2] + near
        or a.box[1] > b.box[3] + near
        or b.box[1] > a.box[3] + near
    ):
        return None
    gap = _gap(cloud, a, b)[0]
    if gap >= cfg.merge_gap:
        return None
    if _joint_span(a, b) > cfg.merge_span_ratio * max(a.span, b.span) + cfg.merge_span_slack:
        return None
    return gap


def _hidden_between(cloud: Cloud, a: Part, b: Part, cfg: PerceptionConfig) -> float | None:
    """The gap (metres) between two pieces of one object that something nearer cuts apart in the
    image, or None: same height, together an object's size, and every pixel on the image line
    between their nearest points nearer the camera than both (or the robot's)."""
    if abs(a.top - b.top) > cfg.merge_top_difference:
        return None
    if _joint_span(a, b) > cfg.merge_hidden_span:
        return None
    gap, i, j = _gap(cloud, a, b)
    h, w = cloud.shape
    (ya, xa), (yb, xb) = divmod(int(cloud.pixel[i]), w), divmod(int(cloud.pixel[j]), w)
    steps = max(abs(xb - xa), abs(yb - ya))
    if steps < 3:
        return None
    t = np.arange(1, steps) / steps
    xs = np.rint(xa + t * (xb - xa)).astype(int)
    ys = np.rint(ya + t * (yb - ya)).astype(int)
    far = min(cloud.depth[ya, xa], cloud.depth[yb, xb]) - _NEARER
    nearer = (cloud.valid[ys, xs] & (cloud.depth[ys, xs] < far)) | cloud.ignore[ys, xs]
    return gap if bool(nearer.all()) else None


def merge_parts(cloud: Cloud, parts: list[Part], cfg: PerceptionConfig) -> list[Part]:
    """Merge, closest pair first, the parts that look like pieces of one object: first those that
    meet, then those cut apart by something in front."""
    parts = list(parts)
    for test in (_touching, _hidden_between):
        while True:
            best: tuple[float, int, int] | None = None
            for i in range(len(parts)):
                for j in range(i + 1, len(parts)):
                    if not _alike(parts[i], parts[j], cfg):
                        continue
                    gap = test(cloud, parts[i], parts[j], cfg)
                    if gap is not None and (best is None or gap < best[0]):
                        best = (gap, i, j)
            if best is None:
                break
            _, i, j = best
            joined = make_part(cloud, np.concatenate([parts[i].members, parts[j].members]))
            parts = [p for k, p in enumerate(parts) if k not in (i, j)] + [joined]
    return parts


def is_object(cloud: Cloud, part: Part, cfg: PerceptionConfig) -> bool:
    """Large enough, not too tall or wide, and resting on the table (or hidden where it would)."""
    if cloud.area[part.members].sum() < cfg.min_area or part.span > cfg.max_footprint:
        return False
    x1, y1, x2, y2 = part.box
    if len(part.members) < cfg.min_thickness * max(x2 - x1, y2 - y1):
        return False
    height = cloud.height[part.members]
    if height.max() > cfg.max_height:
        return False
    return bool(height.min() <= cfg.support_height or _hidden_below(cloud, part))


def _hidden_below(cloud: Cloud, part: Part) -> bool:
    """True when most of the part's lower edge is hidden by something nearer the camera (or by the
    robot), so its resting point is out of sight rather than in the air."""
    h, w = cloud.shape
    ys, xs = np.divmod(cloud.pixel[part.members], w)
    # The lowest pixel of each image column of the part, and the pixel two rows below it.
    order = np.lexsort((ys, xs))
    last = np.flatnonzero(np.diff(xs[order], append=-1))
    rows, cols = ys[order][last], xs[order][last]
    below = np.minimum(rows + 2, h - 1)
    nearer = cloud.valid[below, cols] & (
        cloud.depth[below, cols] < cloud.depth[rows, cols] - _NEARER
    )
    return bool((nearer | cloud.ignore[below, cols]).mean() > 0.5)
