"""The pixels above the table cut into parts (connected components on the image grid with depth
and colour edges), and the parts that look like objects kept; `merge` joins the parts of one
object in between."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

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
NEARER = 0.01
# How far below a part's lower edge (pixels) the first reading is looked for.
_BELOW_PX = 6
# A part lies on another thing when the thing seen just below its lower edge stands at most
# this much lower there (metres; the heights of what carries it).
CARRIED_DROP = 0.06
# The median absolute deviation of a normal distribution, in standard deviations.
_MAD_SIGMA = 1.4826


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

    @cached_property
    def height_map(self) -> np.ndarray:
        """(H * W,) float32 heights above the table of the cloud's pixels, nan elsewhere."""
        out = np.full(self.shape[0] * self.shape[1], np.nan, np.float32)
        out[self.pixel] = self.height
        return out


def above_table(frame: Frame, cfg: PerceptionConfig) -> Cloud:
    """Fit the table and gather the valid, not ignored pixels above it: higher than min_height and
    than noise_sigmas times the table's own height noise at their depth (`table_noise`)."""
    valid = geometry.valid_depth(frame, cfg)
    height = geometry.heights(frame, geometry.fit_table(frame, valid, cfg))
    depth = geometry.depth_of(frame).astype(np.float32, copy=False)
    ignore = np.zeros(valid.shape, bool) if frame.ignore is None else frame.ignore.astype(bool)
    floor = cfg.noise_sigmas * table_noise(height, depth, valid, cfg) * depth * depth
    above = valid & (height > np.maximum(cfg.min_height, floor)) & ~ignore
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
        depth=depth,
        valid=valid,
        ignore=ignore,
    )


def table_noise(
    height: np.ndarray, depth: np.ndarray, valid: np.ndarray, cfg: PerceptionConfig
) -> float:
    """c (1 / metre) of the table's height noise, sigma = c z^2 at depth z (triangulating sensors'
    noise grows with z^2, sim/sensor.py): the median absolute deviation of |height| / z^2 over the
    plane-fit subsample near the plane (objects are a minority there). About 0.3 mm at 1 m for an
    exact depth stored in millimetres, well under min_height; a few mm for a real sensor."""
    s = cfg.plane_stride
    grid = valid[::s, ::s]
    h, z = height[::s, ::s][grid], depth[::s, ::s][grid]
    near = np.abs(h) < cfg.noise_band
    if not near.any():
        return 0.0
    return _MAD_SIGMA * float(np.median(np.abs(h[near]) / (z[near] * z[near])))


def components(cloud: Cloud, cfg: PerceptionConfig) -> tuple[list[np.ndarray], int]:
    """Connected components of the cloud on the 4-neighbour grid, cut where depth jumps or colour
    changes; each as (M,) int64 indices into the cloud, at least min_fragment of them (speckle is
    smaller), at most max_parts, the largest (real frames have a few hundred at most). Also how
    many of min_fragment or more were left out by that cap."""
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
    sizes = np.bincount(label)
    kept = np.flatnonzero(sizes >= cfg.min_fragment)
    left_out = max(0, len(kept) - cfg.max_parts)
    if left_out:
        kept = kept[np.sort(np.argsort(-sizes[kept], kind="stable")[: cfg.max_parts])]
    keep = np.zeros(len(sizes), bool)
    keep[kept] = True
    members = np.flatnonzero(keep[label])
    order = members[np.argsort(label[members], kind="stable")]
    starts = np.flatnonzero(np.diff(label[order], prepend=-1))
    return (np.split(order, starts[1:]) if len(order) else []), left_out


@dataclass
class Part:
    """Some of the cloud: members (M,) indices; mean chroma (3,) and brightness; image box
    (x1, y1, x2, y2) pixels; top metres above the table; a sample (S,) of its members and their
    world points (S, 3), for gaps between parts. Its footprint outline and span (and a k-d tree
    of the sample) are worked out when first asked for: most speckle parts never are."""

    members: np.ndarray
    chroma: np.ndarray
    brightness: float
    box: tuple[int, int, int, int]
    top: float
    sample: np.ndarray
    world: np.ndarray

    @cached_property
    def outline(self) -> np.ndarray:
        """(K, 2) world xy metres outlining the footprint (geometry.outline)."""
        return geometry.outline(self.world[:, :2])

    @cached_property
    def span(self) -> float:
        """Metres across the footprint."""
        return geometry.span(self.outline)

    @cached_property
    def tree(self) -> cKDTree:
        """A k-d tree of the sample's world points, for gaps to other parts."""
        return cKDTree(self.world)


def make_part(cloud: Cloud, members: np.ndarray) -> Part:
    """A part's summary, from its member indices."""
    w = cloud.shape[1]
    ys, xs = np.divmod(cloud.pixel[members], w)
    sample = members[:: max(1, len(members) // _GAP_SAMPLES)]
    return Part(
        members=members,
        chroma=cloud.chroma[members].mean(axis=0),
        brightness=float(cloud.brightness[members].mean()),
        box=(int(xs.min()), int(ys.min()), int(xs.max()) + 1, int(ys.max()) + 1),
        top=float(cloud.height[members].max()),
        sample=sample,
        world=cloud.world[sample],
    )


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
    low = float(height.min())
    if low <= cfg.support_height:
        return True
    hidden, unmeasured, carried = _below(cloud, part)
    return hidden or carried or (unmeasured and low <= cfg.support_height + cfg.support_unmeasured)


def _below(cloud: Cloud, part: Part) -> tuple[bool, bool, bool]:
    """What lies below the part's lower edge in the image: (hidden, unmeasured, carried).
    hidden: most of it is behind something nearer the camera (or the robot), so the resting point
    is out of sight rather than in the air; unmeasured: most of it has no reading in the two rows
    below (a real sensor has none on a silhouette's border, and there a ball's lowest visible
    point rises by 1 to 2 cm; PerceptionConfig.support_unmeasured); carried: most of it is
    another thing above the table, up to CARRIED_DROP lower than the part's edge there (the part
    lies in or on that thing: a ball on a can, a box on a box), or, under the middle third of
    its columns, most of it another thing above the table and not nearer, however much lower (a
    thing stands on what is under its middle: a bowl or a plate on a can overhangs it, the table
    is seen far below it on both sides, and below its middle the can's face is seen, lower by
    the overhang's depth in view)."""
    h, w = cloud.shape
    ys, xs = np.divmod(cloud.pixel[part.members], w)
    # The lowest pixel of each image column of the part; below it, the first reading (or robot
    # pixel) from two to _BELOW_PX rows down.
    order = np.lexsort((ys, xs))
    last = np.flatnonzero(np.diff(xs[order], append=-1))
    rows, cols = ys[order][last], xs[order][last]
    seen = [
        cloud.valid[below, cols] | cloud.ignore[below, cols]
        for below in (np.minimum(rows + step, h - 1) for step in range(_BELOW_PX + 1))
    ]
    unmeasured = ~seen[1] & ~seen[2]
    hidden = np.zeros(len(rows), bool)
    carried = np.zeros(len(rows), bool)
    on_thing = np.zeros(len(rows), bool)
    looking = np.ones(len(rows), bool)
    edge = cloud.height_map[rows * w + cols]
    for step in range(2, _BELOW_PX + 1):
        below = np.minimum(rows + step, h - 1)
        first = looking & seen[step]
        nearer = cloud.depth[below, cols] < cloud.depth[rows, cols] - NEARER
        hidden |= first & (cloud.ignore[below, cols] | nearer)
        under = cloud.height_map[below * w + cols]
        thing = first & ~nearer & (under < edge + NEARER)
        carried |= thing & (under > edge - CARRIED_DROP)
        on_thing |= thing
        looking &= ~seen[step]
    third = (cols.max() - cols.min()) / 3.0
    middle = (cols >= cols.min() + third) & (cols <= cols.max() - third)
    held = carried.mean() > 0.5 or (middle.any() and on_thing[middle].mean() > 0.5)
    return bool(hidden.mean() > 0.5), bool(unmeasured.mean() > 0.5), bool(held)
