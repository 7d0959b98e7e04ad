"""Object proposals: found in the RGB-D frame (`propose`) or given as boxes
(`proposals_from_boxes`, for ground-truth proposals as in RefCOCO evaluation; they need no
depth: a photograph's boxes are kept as they are, without pixels or 3D position)."""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field, replace

import numpy as np

from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.perception import border, geometry, merge, segment, stacks
from grounding.perception.config import PerceptionConfig

log = logging.getLogger(__name__)

# A proposal's top is this percentile of its heights, not the highest: on sensor-model frames
# (sim/sensor.py, 12 scenes, objects at least 90 % visible) the highest reading stands 5.1 mm
# (d435) and 3.5 mm (kinect) above the true top, the 98th percentile 1.8 and 0.7 mm; on clean
# frames both are within 0.2 mm. The centroid stays the mean of the points: the per-axis median
# lies 4 to 5 mm further from the object's centre on every sensor (it leans to the faces turned
# to the camera), and a stray reading far from the object is cut off as a part of its own.
_TOP_PERCENTILE = 98.0
# Its base, likewise: this percentile of its heights (what it stands on: near 0 on the table,
# higher for an object lying in or on another, whose lowest part is hidden or raised).
_BASE_PERCENTILE = 2.0


@dataclass
class Proposal:
    """One object candidate. box: XYXY float pixels (over its pixels and the border a sensor
    lost, `border`); mask: (H, W) bool, its pixels (readings above the table); centroid: mean
    of the points it has (pixels without a reading are no points), world metres (the grasp
    target, as in the paper), None without depth; extent: (dx, dy, dz) metres of the smallest
    box around its points, dx >= dy on the table, dz its top above the table (the 98th
    percentile of its heights, so that a stray reading on a noisy sensor does not raise it);
    yaw: radians of the dx side about world z, in [-pi/2, pi/2); base: metres above the table
    of its lowest points (the 2nd percentile of its heights), None without depth; heights:
    (K,) float32 metres above the table of the mask's K pixels in raster order, None without
    depth (what lies in another's box can be told from the other's points: `base_without`)."""

    box: tuple[float, float, float, float]
    mask: np.ndarray
    centroid: tuple[float, float, float] | None
    extent: tuple[float, float, float] | None
    yaw: float | None
    base: float | None = None
    heights: np.ndarray | None = field(default=None, repr=False)

    def base_without(self, other: Proposal, min_pixels: int = 20) -> float | None:
        """`base` of the points of this proposal that are not `other`'s (a bowl on a can: its
        box, and so its mask, holds the can's points below it), or `base` itself when the two
        share no pixel, or fewer than `min_pixels` of its own are left."""
        if self.heights is None or self.mask.shape != other.mask.shape:
            return self.base
        if len(self.heights) != int(self.mask.sum()):
            return self.base
        shared = other.mask[self.mask]
        if not shared.any() or len(shared) - int(shared.sum()) < min_pixels:
            return self.base
        return float(np.percentile(self.heights[~shared], _BASE_PERCENTILE))


def _check(frame: Frame) -> None:
    """Check the frame again: its arrays may have been replaced after it was built."""
    h, w = frame.rgb.shape[:2]
    depth = None if frame.depth is None else frame.depth.shape
    if frame.rgb.ndim != 3 or depth not in (None, (h, w)):
        raise GroundingError(
            f"depth image {depth} does not match rgb {frame.rgb.shape}: "
            "need rgb (H, W, 3) and depth (H, W) or none."
        )
    if frame.K.shape != (3, 3) or frame.T_world_from_camera.shape != (4, 4):
        raise GroundingError(
            f"K must be 3x3 and T_world_from_camera 4x4, got {frame.K.shape} and "
            f"{frame.T_world_from_camera.shape}."
        )
    if frame.ignore is not None and frame.ignore.shape != (h, w):
        raise GroundingError(f"ignore mask {frame.ignore.shape} does not match rgb {(h, w)}.")


def _proposal(
    cloud: segment.Cloud,
    members: np.ndarray,
    box: tuple[float, float, float, float] | None = None,
) -> Proposal:
    """A proposal from its cloud members; the box is that of its pixels unless given."""
    h, w = cloud.shape
    flat = np.zeros(h * w, bool)
    flat[cloud.pixel[members]] = True
    mask = flat.reshape(h, w)
    if len(members) == 0:
        assert box is not None
        return Proposal(box, mask, None, None, None)
    if box is None:
        ys, xs = np.divmod(cloud.pixel[members], w)
        box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
    world = cloud.world[members]
    dx, dy, yaw = geometry.oriented_box(geometry.outline(world[:, :2]))
    heights = cloud.height[members]
    base, top = (float(v) for v in np.percentile(heights, [_BASE_PERCENTILE, _TOP_PERCENTILE]))
    cx, cy, cz = (float(v) for v in world.mean(axis=0))
    raster = heights[np.argsort(cloud.pixel[members], kind="stable")]
    return Proposal(box, mask, (cx, cy, cz), (dx, dy, top), yaw, base, raster)


@dataclass
class ProposalStats:
    """How a frame's proposals were found: milliseconds per step ("table", "components",
    "merge", "objects", "total"), parts before and after merging, pair tests, and `capped`, a
    sentence when a cap on the work (PerceptionConfig.max_parts, max_pair_tests) was reached,
    else None: the proposals are then those found within the cap."""

    ms: dict[str, float] = field(default_factory=dict)
    parts: int = 0
    merged: int = 0
    tests: int = 0
    capped: str | None = None


def _parts(
    frame: Frame, cfg: PerceptionConfig, stats: ProposalStats
) -> tuple[segment.Cloud, list[segment.Part]]:
    _check(frame)
    t0 = time.perf_counter()
    cloud = segment.above_table(frame, cfg)
    t1 = time.perf_counter()
    members, left_out = segment.components(cloud, cfg)
    parts = [segment.make_part(cloud, m) for m in members]
    t2 = time.perf_counter()
    merged = merge.merge_parts(cloud, parts, cfg)
    objects = stacks.split_stacks(cloud, merged.parts)
    t3 = time.perf_counter()
    stats.ms.update(table=1e3 * (t1 - t0), components=1e3 * (t2 - t1), merge=1e3 * (t3 - t2))
    stats.parts, stats.merged, stats.tests = len(parts), len(merged.parts), merged.tests
    capped = []
    if left_out:
        capped.append(f"{left_out} of {len(parts) + left_out} parts left out (max_parts)")
    if merged.capped:
        capped.append(f"merging stopped after {merged.tests} pair tests (max_pair_tests)")
    if capped:
        stats.capped = "; ".join(capped)
        log.warning("proposals capped: %s", stats.capped)
    return cloud, objects


def _reach_borders(
    frame: Frame, cloud: segment.Cloud, proposals: list[Proposal], cfg: PerceptionConfig
) -> list[Proposal]:
    """The proposals' boxes grown over the border pixels the depth did not put above the table
    (`border.reach`; the mask keeps the pixels with readings that make the object's points); the
    table's colour is the median of the read pixels on it."""
    above = np.zeros(cloud.shape, bool)
    above.ravel()[cloud.pixel] = True
    below = ~above & ~cloud.ignore
    on_table = below & cloud.valid
    if not proposals or not on_table.any():
        return proposals
    table = np.median(frame.rgb[on_table], axis=0)
    masks = border.reach(frame, [p.mask for p in proposals], below, ~cloud.valid, table, cfg)
    out = []
    for p, mask in zip(proposals, masks, strict=True):
        if mask is p.mask:
            out.append(p)
            continue
        ys, xs = np.nonzero(mask)
        box = (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))
        out.append(replace(p, box=box))
    return out


def propose(frame: Frame, cfg: PerceptionConfig | None = None) -> list[Proposal]:
    """The objects resting on the table, found from the RGB-D frame alone; sorted by box, left
    to right. Reads rgb, depth, K, T_world_from_camera and ignore only; GroundingError
    (geometry.NO_DEPTH) for a frame without depth readings."""
    return propose_with_stats(frame, cfg)[0]


def propose_with_stats(
    frame: Frame, cfg: PerceptionConfig | None = None
) -> tuple[list[Proposal], ProposalStats]:
    """`propose`, with how the proposals were found (time per step, whether a cap was reached)."""
    cfg = cfg or PerceptionConfig()
    start = time.perf_counter()
    stats = ProposalStats()
    _check(frame)
    if not geometry.has_depth(frame, cfg):
        raise GroundingError(geometry.NO_DEPTH)
    cloud, parts = _parts(frame, cfg, stats)
    t = time.perf_counter()
    proposals = [_proposal(cloud, p.members) for p in parts if segment.is_object(cloud, p, cfg)]
    proposals = _reach_borders(frame, cloud, proposals, cfg)
    end = time.perf_counter()
    stats.ms.update(objects=1e3 * (end - t), total=1e3 * (end - start))
    return sorted(proposals, key=lambda p: (p.box[0], p.box[1])), stats


def proposals_from_boxes(
    frame: Frame,
    boxes: np.ndarray | list,
    cfg: PerceptionConfig | None = None,
    stats: ProposalStats | None = None,
) -> list[Proposal]:
    """Proposals for given (M, 4) XYXY pixel boxes, kept exactly and in order. The mask holds
    the above-table pixels in the box of the parts that lie mostly inside it (else of the part
    with most pixels in it); centroid and extent come from those pixels. Without depth readings
    (an RGB image) no table plane is fitted: the masks are empty, centroid and extent None.
    `stats`, when given, is filled with how the parts were found (and whether a cap was hit)."""
    cfg = cfg or PerceptionConfig()
    arr = np.asarray(boxes, dtype=float)
    if arr.size == 0:
        arr = arr.reshape(0, 4)
    if arr.ndim != 2 or arr.shape[1] != 4:
        raise GroundingError(f"boxes must be an (M, 4) array of [x1, y1, x2, y2], got {arr.shape}.")
    bad = ~np.isfinite(arr).all(axis=1) | (arr[:, 2] <= arr[:, 0]) | (arr[:, 3] <= arr[:, 1])
    if bad.any():
        raise GroundingError(
            f"box {arr[np.argmax(bad)].tolist()} is not a valid [x1, y1, x2, y2] pixel box "
            "with x2 > x1 and y2 > y1."
        )
    _check(frame)
    if not geometry.has_depth(frame, cfg):
        empty = np.zeros(frame.rgb.shape[:2], bool)
        return [
            Proposal((float(x1), float(y1), float(x2), float(y2)), empty.copy(), None, None, None)
            for x1, y1, x2, y2 in arr
        ]
    cloud, parts = _parts(frame, cfg, stats if stats is not None else ProposalStats())
    owner = np.full(len(cloud.pixel), len(parts))
    for k, part in enumerate(parts):
        owner[part.members] = k
    sizes = np.array([len(p.members) for p in parts] + [1])
    ys, xs = np.divmod(cloud.pixel, cloud.shape[1])
    out = []
    for box in arr:
        # Pixels whose centres lie in the box.
        cx, cy = xs + 0.5, ys + 0.5
        inside = (cx >= box[0]) & (cx <= box[2]) & (cy >= box[1]) & (cy <= box[3])
        # Counts of inside pixels per part; the last slot collects pixels of no part.
        counts = np.bincount(owner[inside], minlength=len(parts) + 1)
        keep = counts * 2 >= sizes
        keep[-1] = False
        if not keep.any() and counts[:-1].any():
            keep[np.argmax(counts[:-1])] = True
        members = np.flatnonzero(inside & keep[owner])
        x1, y1, x2, y2 = (float(v) for v in box)
        out.append(_proposal(cloud, members, (x1, y1, x2, y2)))
    return out
