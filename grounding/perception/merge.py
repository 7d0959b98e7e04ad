"""Parts of one object joined, closest pair first: first the pieces that meet (a cup and its
inside, a mug and its handle), then those that something nearer cuts apart in the image.

The pieces that meet are found on a region adjacency graph built once from the label image
(which parts come within `adjacency_px` of each other); a merge joins the two nodes' neighbours,
and only the new part's pairs are tested again, so the work grows with the parts' borders, not
with the square of their number. Every pair test is counted against `max_pair_tests`, a cap that
real frames stay far below and that, when reached, ends merging and is reported.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from grounding.perception import geometry
from grounding.perception.config import PerceptionConfig
from grounding.perception.segment import NEARER, Cloud, Part, make_part


@dataclass
class MergeResult:
    """The parts after merging, how many pair tests that took and whether the cap stopped it."""

    parts: list[Part]
    tests: int
    capped: bool


def adjacent_pairs(cloud: Cloud, parts: list[Part], radius: int) -> np.ndarray:
    """(E, 2) int64 unique index pairs i < j of the parts that have pixels within `radius`
    pixels of each other (in both image directions), from the label image; only each part's
    border pixels (a 4-neighbour with another label) are scanned."""
    h, w = cloud.shape
    label = np.full(h * w, -1, np.int64)
    for k, part in enumerate(parts):
        label[cloud.pixel[part.members]] = k
    pixel = np.concatenate([cloud.pixel[p.members] for p in parts]) if parts else np.zeros(0, int)
    ys, xs = np.divmod(pixel, w)
    own = label[pixel]
    border = np.zeros(len(pixel), bool)
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        y, x = np.clip(ys + dy, 0, h - 1), np.clip(xs + dx, 0, w - 1)
        border |= label[y * w + x] != own
    ys, xs, own = ys[border], xs[border], own[border]
    pairs = []
    for dy in range(radius + 1):
        for dx in range(-radius, radius + 1):
            if dy == 0 and dx <= 0:
                continue
            y, x = ys + dy, xs + dx
            inside = (y < h) & (x >= 0) & (x < w)
            other = label[y[inside] * w + x[inside]]
            mine = own[inside]
            differ = (other >= 0) & (other != mine)
            a, b = mine[differ], other[differ]
            pairs.append(np.minimum(a, b) * len(parts) + np.maximum(a, b))
    codes = np.unique(np.concatenate(pairs)) if pairs else np.zeros(0, np.int64)
    return np.stack([codes // max(len(parts), 1), codes % max(len(parts), 1)], axis=1)


def _alike(a: Part, b: Part, cfg: PerceptionConfig) -> bool:
    """Same colour: mean chromaticities and brightness close."""
    ratio = a.brightness / b.brightness
    return bool(
        np.abs(a.chroma - b.chroma).sum() < cfg.merge_color
        and 1.0 / cfg.brightness_jump < ratio < cfg.brightness_jump
    )


def _gap(a: Part, b: Part) -> tuple[float, int, int]:
    """Smallest distance (metres) between the parts' sampled points, and that pair's indices."""
    dist, nearest = b.tree.query(a.world)
    i = int(np.argmin(dist))
    return float(dist[i]), int(a.sample[i]), int(b.sample[nearest[i]])


def _joint_span(a: Part, b: Part) -> float:
    return geometry.span(geometry.outline(np.vstack([a.outline, b.outline])))


def _touching(cloud: Cloud, a: Part, b: Part, cfg: PerceptionConfig) -> float | None:
    """The gap (metres) between two pieces of one object that meet, or None when they look like
    two objects."""
    near = 2
    if (
        a.box[0] > b.box[2] + near
        or b.box[0] > a.box[2] + near
        or a.box[1] > b.box[3] + near
        or b.box[1] > a.box[3] + near
    ):
        return None
    gap = _gap(a, b)[0]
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
    gap, i, j = _gap(a, b)
    h, w = cloud.shape
    (ya, xa), (yb, xb) = divmod(int(cloud.pixel[i]), w), divmod(int(cloud.pixel[j]), w)
    steps = max(abs(xb - xa), abs(yb - ya))
    if steps < 3:
        return None
    t = np.arange(1, steps) / steps
    xs = np.rint(xa + t * (xb - xa)).astype(int)
    ys = np.rint(ya + t * (yb - ya)).astype(int)
    far = min(cloud.depth[ya, xa], cloud.depth[yb, xb]) - NEARER
    nearer = (cloud.valid[ys, xs] & (cloud.depth[ys, xs] < far)) | cloud.ignore[ys, xs]
    return gap if bool(nearer.all()) else None


def _hidden_pairs(
    parts: dict[int, Part], cfg: PerceptionConfig, only: int | None = None
) -> list[tuple[int, int]]:
    """Pairs that may be one object cut apart, by the cheap checks at once (alike, tops within
    merge_top_difference, and the means of their sampled points within merge_hidden_span: each
    mean lies in its part's hull, so two further apart span more together): all such pairs, or
    those of part `only`."""
    keys = list(parts)
    chroma = np.array([parts[k].chroma for k in keys]).reshape(-1, 3)
    bright = np.array([parts[k].brightness for k in keys])
    top = np.array([parts[k].top for k in keys])
    centre = np.array([parts[k].world[:, :2].mean(axis=0) for k in keys]).reshape(-1, 2)
    if only is None:
        i, j = np.triu_indices(len(keys), 1)
    else:
        j = np.array([k for k, key in enumerate(keys) if key != only], int)
        i = np.full(len(j), keys.index(only))
    ratio = bright[i] / bright[j]
    ok = np.abs(chroma[i] - chroma[j]).sum(axis=1) < cfg.merge_color
    ok &= (1.0 / cfg.brightness_jump < ratio) & (ratio < cfg.brightness_jump)
    ok &= np.abs(top[i] - top[j]) <= cfg.merge_top_difference
    ok &= np.hypot(*(centre[i] - centre[j]).T) <= cfg.merge_hidden_span
    return [(keys[a], keys[b]) for a, b in zip(i[ok].tolist(), j[ok].tolist(), strict=True)]


PairTest = Callable[[Cloud, Part, Part, PerceptionConfig], "float | None"]


class _Merger:
    """The greedy merge over a graph of candidate pairs: a heap of the pairs that pass the test,
    smallest gap first; a merged part replaces its two and only its own pairs are tested (its
    candidates from `partners`); pairs whose part has been merged away are skipped."""

    def __init__(self, cloud: Cloud, parts: list[Part], cfg: PerceptionConfig) -> None:
        self.cloud, self.cfg = cloud, cfg
        self.parts: dict[int, Part] = dict(enumerate(parts))
        self.next_id = len(parts)
        self.tests = 0
        self.capped = False

    def run(
        self,
        test: PairTest,
        pairs: list[tuple[int, int]],
        partners: Callable[[int, set[int]], Iterable[int]],
    ) -> None:
        """Merge by `test`, starting from the candidate `pairs`, until no pair passes or the cap
        on pair tests is reached; partners(new, around) gives a merged part's candidates, where
        `around` are the candidates of the two it joins."""
        graph: dict[int, set[int]] = {k: set() for k in self.parts}
        for a, b in pairs:
            graph[a].add(b)
            graph[b].add(a)
        heap: list[tuple[float, int, int]] = []
        for a, b in pairs:
            self._push(heap, test, a, b)
        while heap and not self.capped:
            _, a, b = heapq.heappop(heap)
            if a not in self.parts or b not in self.parts:
                continue
            members = np.concatenate([self.parts.pop(a).members, self.parts.pop(b).members])
            new = self.next_id
            self.next_id += 1
            self.parts[new] = make_part(self.cloud, members)
            around = (graph.pop(a) | graph.pop(b)) - {a, b}
            for k in around:
                graph[k] -= {a, b}
            graph[new] = set(partners(new, around))
            for k in sorted(graph[new]):
                graph[k].add(new)
                self._push(heap, test, k, new)

    def _push(self, heap: list[tuple[float, int, int]], test: PairTest, a: int, b: int) -> None:
        """Test one pair (after the cheap colour check) and queue it if it passes."""
        pa, pb = self.parts[a], self.parts[b]
        if self.capped or not _alike(pa, pb, self.cfg):
            return
        self.tests += 1
        self.capped = self.tests >= self.cfg.max_pair_tests
        gap = test(self.cloud, pa, pb, self.cfg)
        if gap is not None:
            heapq.heappush(heap, (gap, a, b))


def merge_parts(cloud: Cloud, parts: list[Part], cfg: PerceptionConfig) -> MergeResult:
    """Merge, closest pair first, the parts that look like pieces of one object: first those that
    meet (neighbours in the region adjacency graph), then those cut apart by something in front
    (every pair of alike parts left, with the same graph update after each merge)."""
    merger = _Merger(cloud, parts, cfg)
    touching = [(int(a), int(b)) for a, b in adjacent_pairs(cloud, parts, cfg.adjacency_px)]
    merger.run(_touching, touching, lambda new, around: around)
    if not merger.capped:
        merger.run(
            _hidden_between,
            _hidden_pairs(merger.parts, cfg),
            lambda new, around: [b for _, b in _hidden_pairs(merger.parts, cfg, only=new)],
        )
    return MergeResult(list(merger.parts.values()), merger.tests, merger.capped)
