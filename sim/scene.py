"""Deterministic tabletop scenes: which objects, where (a seed gives the same scene every time).

Categories and colours repeat often, so that spatial words are needed to tell objects apart;
objects stand on the table without touching, inside the arm's reach (`layout.in_workspace`).
Crowded scenes (up to 30 objects) get smaller sizes and compact categories until they fit.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

import numpy as np

from sim import layout
from sim.errors import SimError
from sim.objects import CATEGORIES, COLORS, DIMS, ROUND, SIZES, ObjectSpec, footprint

MAX_OBJECTS = 30
# Chance that a new object copies the category of an earlier one, and then also its colour.
REPEAT_CATEGORY = 0.2
REPEAT_COLOR = 0.3
# Each extent is scaled by a factor drawn in 1 +- DIMS_JITTER (a size names a range, not a value).
DIMS_JITTER = 0.05
# Gaps (m) tried in turn between neighbouring footprints: roomy first, tight when crowded.
GAPS = (0.025, 0.012, 0.006, 0.002)
CANDIDATES = 256  # positions drawn per try
# The summed footprint area (at the tightest gap) may cover at most this share of the workspace.
MAX_COVER = 0.42
# Categories an object is changed to when even its small size does not fit.
COMPACT = ("ball", "block", "can", "cup", "bottle")
MAX_SHRINKS = 8


@dataclass(frozen=True)
class SceneConfig:
    """seed: any non-negative integer; objects: how many objects, 1..30."""

    seed: int = 0
    objects: int = 8

    def __post_init__(self) -> None:
        if not _is_int(self.seed) or self.seed < 0:
            raise SimError(f"seed must be a non-negative integer, got {self.seed!r}.")
        if not _is_int(self.objects) or not 1 <= self.objects <= MAX_OBJECTS:
            raise SimError(
                f"the number of objects must be an integer from 1 to {MAX_OBJECTS}, "
                f"got {self.objects!r}."
            )
        # numpy integers are welcome; store plain ints so records serialise as JSON.
        object.__setattr__(self, "seed", int(self.seed))
        object.__setattr__(self, "objects", int(self.objects))


def _is_int(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def _workspace_area() -> float:
    return layout.WORKSPACE_HALF_ANGLE * (layout.WORKSPACE_R_MAX**2 - layout.WORKSPACE_R_MIN**2)


def _dims(rng: np.random.Generator, category: str, size: str) -> tuple[float, float, float]:
    """Nominal extents of a category and size, jittered, rounded to the millimetre."""
    base = np.array(DIMS[category][SIZES.index(size)])
    scale = 1.0 + rng.uniform(-DIMS_JITTER, DIMS_JITTER, 3)
    if category in ROUND:
        scale[1] = scale[0]
    if category in ("ball", "block"):
        scale[:] = scale[0]
    dx, dy, dz = (round(float(v), 3) for v in base * scale)
    return dx, dy, dz


def _shrink(rng: np.random.Generator, spec: ObjectSpec) -> ObjectSpec:
    """The same object one size smaller, or a small compact object when it is already small."""
    i = SIZES.index(spec.size)
    if i > 0:
        return replace(spec, size=SIZES[i - 1], dims=_dims(rng, spec.category, SIZES[i - 1]))
    category = str(rng.choice(COMPACT))
    return replace(spec, category=category, size="small", dims=_dims(rng, category, "small"))


def _draw_objects(rng: np.random.Generator, k: int) -> list[ObjectSpec]:
    """k objects with categories, colours, sizes and yaws; not yet placed (x = y = 0)."""
    specs: list[ObjectSpec] = []
    colors = list(COLORS)
    for i in range(k):
        if specs and rng.random() < REPEAT_CATEGORY:
            earlier = specs[int(rng.integers(len(specs)))]
            category = earlier.category
            same = rng.random() < REPEAT_COLOR
            color = earlier.color if same else colors[int(rng.integers(len(colors)))]
        else:
            category = CATEGORIES[int(rng.integers(len(CATEGORIES)))]
            color = colors[int(rng.integers(len(colors)))]
        size = SIZES[int(rng.integers(len(SIZES)))]
        yaw = round(float(rng.uniform(-math.pi, math.pi)), 4)
        dims = _dims(rng, category, size)
        specs.append(ObjectSpec(i + 1, category, color, size, 0.0, 0.0, yaw, dims))
    return specs


def _fit_budget(rng: np.random.Generator, specs: list[ObjectSpec]) -> list[ObjectSpec]:
    """Shrinks the largest objects until their footprints cover at most MAX_COVER of the table."""
    budget = MAX_COVER * _workspace_area()

    def area(s: ObjectSpec) -> float:
        return math.pi * (footprint(s)[2] + 0.5 * GAPS[-1]) ** 2

    specs = list(specs)
    while sum(area(s) for s in specs) > budget:
        i = max(range(len(specs)), key=lambda j: (area(specs[j]), -j))
        specs[i] = _shrink(rng, specs[i])
    return specs


def _candidates(rng: np.random.Generator, n: int) -> np.ndarray:
    """(n, 2) positions uniform over the workspace's annulus sector, metres."""
    r2 = rng.uniform(layout.WORKSPACE_R_MIN**2, layout.WORKSPACE_R_MAX**2, n)
    theta = rng.uniform(-layout.WORKSPACE_HALF_ANGLE, layout.WORKSPACE_HALF_ANGLE, n)
    r = np.sqrt(r2)
    return np.stack([r * np.cos(theta), r * np.sin(theta)], axis=1)


def _place(
    rng: np.random.Generator, spec: ObjectSpec, placed: list[tuple[float, float, float]]
) -> ObjectSpec | None:
    """spec moved to a free spot (largest gap in GAPS that has one), or None where none is free."""
    held = np.array(placed, float).reshape(-1, 3)
    # The footprint's centre is offset from the origin for mugs: it moves with the candidate.
    ox, oy, radius = footprint(replace(spec, x=0.0, y=0.0))
    for gap in GAPS:
        xy = np.round(_candidates(rng, CANDIDATES), 4)
        dist = np.linalg.norm(xy[:, None, :] + (ox, oy) - held[None, :, :2], axis=2)
        free = np.all(dist >= held[None, :, 2] + radius + gap, axis=1)
        for x, y in xy[free].tolist():
            if layout.in_workspace(x, y):
                return replace(spec, x=x, y=y)
    return None


def sample_scene(cfg: SceneConfig) -> list[ObjectSpec]:
    """The cfg.objects objects of scene cfg.seed, ids 1..K in sampling order, placed apart."""
    rng = np.random.default_rng(cfg.seed)
    specs = _fit_budget(rng, _draw_objects(rng, cfg.objects))
    placed: list[tuple[float, float, float]] = []
    out: dict[int, ObjectSpec] = {}
    # Big objects first: they are the hardest to fit once the table fills up.
    for spec in sorted(specs, key=lambda s: (-footprint(s)[2], s.id)):
        moved = _place(rng, spec, placed)
        for _ in range(MAX_SHRINKS):
            if moved is not None:
                break
            spec = _shrink(rng, spec)
            moved = _place(rng, spec, placed)
        if moved is None:
            raise RuntimeError(f"scene {cfg.seed}: no room left for object {spec.id}.")
        out[moved.id] = moved
        placed.append(footprint(moved))
    return [out[i] for i in sorted(out)]
