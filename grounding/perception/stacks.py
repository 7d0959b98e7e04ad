"""One object standing on another of the same colour, told apart: a part with a level face (the
lower object's top, seen around what stands on it) and most of what rises above that face
standing inside its outline is cut just above the face. A mug on a box of its colour, a ball on
a block, a ball on a plate: colour and depth run on from one to the other, so the components and
the merge see one object.

A bowl's or a cup's floor is level too, but its walls rise around it, outside its outline; a
box, a can or a plate alone has a level top with nothing above it; a ball or a bottle has no
level face of any size, only its very top. So one object is not cut, on the development stacks
(seed 1002) or the plain generated scenes.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage
from scipy.spatial import Delaunay, QhullError

from grounding.perception import geometry
from grounding.perception.segment import Cloud, Part, make_part

# A pixel is on a level face when its height changes by at most this much per metre across to
# each of its 4-neighbours in the part (a slope under 14 degrees; a wall seen from above changes
# by far more).
LEVEL_SLOPE = 0.25
# A face is the level pixels within LEVEL_BAND of one height (metres; 2 mm bins searched) ...
LEVEL_BAND = 0.003
_BIN_M = 0.002
# ... that cover at least LEVEL_SHARE of the part's surface (seen face-on).
LEVEL_SHARE = 0.05
# What rises more than RISE_M above the face (at least MIN_ABOVE pixels of it), and of that at
# least INSIDE within the face's outline, stands on it.
RISE_M = 0.01
MIN_ABOVE = 100
INSIDE = 0.5
# The cut lies this far above the face: the upper object's lowest readings go with the lower.
CUT_M = 0.005
# Faces tried per part, the largest first.
_FACES = 3


def level(cloud: Cloud, parts: list[Part]) -> np.ndarray:
    """(N,) bool over the cloud: which pixels of the parts lie on a level face (`LEVEL_SLOPE` to
    every 4-neighbour of the same part, and at least one such neighbour); all parts at once."""
    h, w = cloud.shape
    owner = np.full(len(cloud.pixel), -1, np.int64)
    for k, part in enumerate(parts):
        owner[part.members] = k
    index = np.full(h * w, -1, np.int64)
    index[cloud.pixel] = np.arange(len(cloud.pixel))
    flat = owner >= 0
    seen = np.zeros(len(cloud.pixel), bool)
    ys, xs = np.divmod(cloud.pixel, w)
    for dy, dx in ((0, 1), (0, -1), (1, 0), (-1, 0)):
        y, x = ys + dy, xs + dx
        a = np.flatnonzero(flat & (y >= 0) & (y < h) & (x >= 0) & (x < w))
        b = index[y[a] * w + x[a]]
        same = (b >= 0) & (owner[np.maximum(b, 0)] == owner[a])
        a, b = a[same], b[same]
        rise = np.abs(cloud.world[a, 2] - cloud.world[b, 2])
        across = np.hypot(
            cloud.world[a, 0] - cloud.world[b, 0], cloud.world[a, 1] - cloud.world[b, 1]
        )
        flat[a[rise > LEVEL_SLOPE * across + 1e-4]] = False
        seen[a] = True
    return flat & seen


def _inside(points: np.ndarray, outline: np.ndarray) -> np.ndarray:
    """(N,) bool: which (N, 2) points lie inside the convex hull of the (K, 2) outline."""
    try:
        return Delaunay(outline).find_simplex(points) >= 0
    except (QhullError, ValueError):  # a face too thin to have an inside
        return np.zeros(len(points), bool)


def cut_height(cloud: Cloud, part: Part, flat: np.ndarray) -> tuple[float, np.ndarray] | None:
    """Metres above the table at which the part is two objects, one standing on the other's
    level face, and that face's outline ((K, 2) world xy); None when it is one object. `flat`:
    `level` of the cloud."""
    members = part.members
    heights = cloud.height[members]
    on_face = flat[members]
    if not on_face.any():
        return None
    area = cloud.area[members]
    total = float(area.sum())
    bins = np.floor(heights[on_face] / _BIN_M).astype(np.int64)
    weight = np.bincount(bins, weights=area[on_face])
    xy = cloud.world[members, :2]
    for b in np.argsort(-weight, kind="stable")[:_FACES]:
        face = on_face & (np.abs(heights - (b + 0.5) * _BIN_M) <= LEVEL_BAND)
        if area[face].sum() < LEVEL_SHARE * total:
            break
        top = float(heights[face].mean())
        above = heights > top + RISE_M
        if above.sum() < MIN_ABOVE:
            continue
        outline = geometry.outline(xy[face])
        if _inside(xy[above], outline).mean() >= INSIDE:
            return top + CUT_M, outline
    return None


def _standing(cloud: Cloud, members: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """(M,) bool: which of the members above the cut make the object that stands on the face:
    the pieces of them connected in the image (4-neighbours) that lie mostly inside the face's
    outline (`inside`, per member; a box's far edge, seen beside what stands on it, is not)."""
    w = cloud.shape[1]
    ys, xs = np.divmod(cloud.pixel[members], w)
    y0, x0 = ys.min(), xs.min()
    grid = np.zeros((ys.max() - y0 + 1, xs.max() - x0 + 1), bool)
    grid[ys - y0, xs - x0] = True
    labels, _ = ndimage.label(grid)
    piece = labels[ys - y0, xs - x0]
    share = np.bincount(piece, weights=inside) / np.maximum(np.bincount(piece), 1)
    return share[piece] >= INSIDE


def split_stacks(cloud: Cloud, parts: list[Part]) -> list[Part]:
    """The parts, each that is one object standing on another (`cut_height`) as two: what
    stands on the face, and the rest."""
    large = [part for part in parts if len(part.members) >= 2 * MIN_ABOVE]
    flat = level(cloud, large)
    out = []
    for part in parts:
        found = cut_height(cloud, part, flat) if len(part.members) >= 2 * MIN_ABOVE else None
        if found is None:
            out.append(part)
            continue
        cut, outline = found
        heights = cloud.height[part.members]
        inside = _inside(cloud.world[part.members, :2], outline)
        # Low and beyond the face (a plate's raised rim, which the object's foot may touch in
        # the image): the lower object's.
        rim = (heights < cut - CUT_M + RISE_M) & ~inside
        high = np.flatnonzero((heights > cut) & ~rim)
        upper = np.zeros(len(part.members), bool)
        upper[high[_standing(cloud, part.members[high], inside[high])]] = True
        if upper.sum() < MIN_ABOVE:
            out.append(part)
            continue
        out.extend(make_part(cloud, part.members[side]) for side in (~upper, upper))
    return out
