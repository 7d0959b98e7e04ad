"""How the generator reads a scene: image-space facts of each object and spatial tests with margins.

Objects are plain dicts in the scene.json schema (`id`, `category`, `color`, `size`, `position`,
`dims`, `box` XYXY pixels, `visible_fraction`) plus `u` (image x of the position, pixels) and
`depth` (distance of the position along the camera's viewing axis, metres), added by `with_view`.
Every test answers TRUE, FALSE or MAYBE: MAYBE marks a borderline case a person could read
either way, so an expression that leans on it is never called unambiguous.
"""

from __future__ import annotations

import math
from enum import Enum
from typing import Any

import numpy as np

Obj = dict[str, Any]

# Margins, chosen so that a true relation is plain to see in a 640x480 frame (our choice).
GAP_PX = 6.0  # "left of": the target's box ends at least this far before the landmark's begins.
ORDER_PX = 20.0  # leftmost / ordinals / middle: neighbours at least this far apart in image x.
DEPTH_TRUE_M = 0.07  # "behind" / "in front of": at least this much farther / nearer the camera.
DEPTH_FALSE_M = 0.02  # ... and no more than this is plainly not behind.
DEPTH_ORDER_M = 0.05  # closest / farthest: the winner leads the next one by this much.
IN_LINE_FRACTION = 0.3  # "behind": boxes overlap horizontally by this part of the narrower one.
NEXT_TO_M = (0.04, 0.09)  # footprint gap: TRUE at or below the first, FALSE at or above the second.
NEAR_M = (0.08, 0.15)
VOLUME_RATIO = 2.0  # biggest / smallest: the winner has at least twice the runner-up's volume.
SIDE_M = 0.04  # robot's left / right: world |y| beyond this (the camera looks along y = 0).


class Truth(Enum):
    """Three-valued answer of a spatial test."""

    FALSE = 0
    MAYBE = 1
    TRUE = 2


def with_view(objects: list[Obj], K: np.ndarray, T_world_from_camera: np.ndarray) -> list[Obj]:
    """Copies of `objects` with `u` (pixels) and `depth` (metres); K (3, 3), pose (4, 4)."""
    T_cam_from_world = np.linalg.inv(np.asarray(T_world_from_camera, float))
    out = []
    for obj in objects:
        p = T_cam_from_world @ np.array([*obj["position"], 1.0])
        u = float(K[0][0] * p[0] / p[2] + K[0][2])
        out.append({**obj, "u": round(u, 2), "depth": round(float(p[2]), 4)})
    return out


def volume(obj: Obj) -> float:
    """Bounding volume, cubic metres."""
    dx, dy, dz = obj["dims"]
    return float(dx * dy * dz)


def footprint_gap(a: Obj, b: Obj) -> float:
    """Distance between two objects' footprints on the table, metres (negative when they touch)."""
    ra = 0.5 * max(a["dims"][0], a["dims"][1])
    rb = 0.5 * max(b["dims"][0], b["dims"][1])
    return math.dist(a["position"][:2], b["position"][:2]) - ra - rb


def _x_overlap(a: Obj, b: Obj) -> float:
    """Horizontal overlap of the two boxes as a part of the narrower one (0 when apart)."""
    (a1, _, a2, _), (b1, _, b2, _) = a["box"], b["box"]
    narrow = max(min(a2 - a1, b2 - b1), 1e-6)
    return max(0.0, min(a2, b2) - max(a1, b1)) / narrow


def _band(value: float, true_at: float, false_at: float) -> Truth:
    """TRUE when value <= true_at, FALSE when value >= false_at, MAYBE between."""
    if value <= true_at:
        return Truth.TRUE
    if value >= false_at:
        return Truth.FALSE
    return Truth.MAYBE


def relation(name: str, obj: Obj, landmark: Obj) -> Truth:
    """Whether `obj` stands in relation `name` (one of RELATIONS) to `landmark`."""
    if name in ("left_of", "right_of"):
        a, b = (obj, landmark) if name == "left_of" else (landmark, obj)
        if a["box"][2] + GAP_PX <= b["box"][0]:
            return Truth.TRUE
        return Truth.FALSE if a["u"] >= b["u"] else Truth.MAYBE
    if name in ("behind", "in_front_of"):
        ahead = obj["depth"] - landmark["depth"]
        if name == "in_front_of":
            ahead = -ahead
        overlap = _x_overlap(obj, landmark)
        if ahead <= DEPTH_FALSE_M or overlap == 0.0:
            return Truth.FALSE
        if ahead >= DEPTH_TRUE_M and overlap >= IN_LINE_FRACTION:
            return Truth.TRUE
        return Truth.MAYBE
    if name == "next_to":
        return _band(footprint_gap(obj, landmark), *NEXT_TO_M)
    if name == "near":
        return _band(footprint_gap(obj, landmark), *NEAR_M)
    raise ValueError(f"unknown relation {name!r}; valid: {', '.join(RELATIONS)}")


RELATIONS = ("left_of", "right_of", "next_to", "near", "behind", "in_front_of")


def between(obj: Obj, a: Obj, b: Obj) -> Truth:
    """Whether `obj` stands between `a` and `b` as a person sees it across the table: its box
    clear of both in image x on opposite sides (TRUE), or its centre between theirs (MAYBE), and
    no farther in depth from the nearer of them than their own depth difference allows."""
    left, right = (a, b) if a["u"] <= b["u"] else (b, a)
    lo, hi = sorted((left["depth"], right["depth"]))
    if not lo - DEPTH_TRUE_M <= obj["depth"] <= hi + DEPTH_TRUE_M:
        return Truth.FALSE
    if (
        relation("right_of", obj, left) is Truth.TRUE
        and relation("left_of", obj, right) is Truth.TRUE
    ):
        return Truth.TRUE
    return Truth.MAYBE if left["u"] < obj["u"] < right["u"] else Truth.FALSE


def _pick(values: list[tuple[float, int]], margin: float) -> tuple[list[int], list[int]]:
    """(sure, maybe) for the smallest value: sure when it leads the others by `margin`."""
    ranked = sorted(values)
    best, rest = ranked[0], ranked[1:]
    close = [i for v, i in rest if v - best[0] < margin]
    return [best[1]], close


def extreme(name: str, group: list[Obj]) -> tuple[list[int], list[int]]:
    """(sure, maybe) ids of the member of `group` that is `name` (one of EXTREMES)."""
    if not group:
        return [], []
    if name in ("leftmost", "rightmost"):
        sign = 1.0 if name == "leftmost" else -1.0
        return _pick([(sign * o["u"], o["id"]) for o in group], ORDER_PX)
    if name in ("closest", "farthest"):
        sign = 1.0 if name == "closest" else -1.0
        return _pick([(sign * o["depth"], o["id"]) for o in group], DEPTH_ORDER_M)
    if name in ("biggest", "smallest"):
        sign = -1.0 if name == "biggest" else 1.0
        return _pick([(sign * math.log(volume(o)), o["id"]) for o in group], math.log(VOLUME_RATIO))
    if name == "middle":
        if len(group) not in (3, 5):
            return [], []
        return nth(len(group) // 2 + 1, "left", group)
    raise ValueError(f"unknown extreme {name!r}; valid: {', '.join(EXTREMES)}")


EXTREMES = ("leftmost", "rightmost", "middle", "closest", "farthest", "biggest", "smallest")


def nth(n: int, side: str, group: list[Obj]) -> tuple[list[int], list[int]]:
    """(sure, maybe) ids of the n-th (1-based) member of `group` counted from image `side`."""
    sign = 1.0 if side == "left" else -1.0
    ranked = sorted(group, key=lambda o: sign * o["u"])
    if n > len(ranked):
        return [], []
    target = ranked[n - 1]
    maybe = [o["id"] for o in ranked if o is not target and abs(o["u"] - target["u"]) < ORDER_PX]
    return [target["id"]], maybe


def robot_side(side: str, obj: Obj) -> Truth:
    """Whether `obj` is on the robot's own `side` ("left" = world +y = image right)."""
    y = obj["position"][1] if side == "left" else -obj["position"][1]
    return Truth.TRUE if y > SIDE_M else (Truth.FALSE if y < -SIDE_M else Truth.MAYBE)
