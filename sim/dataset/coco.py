"""Where a generated set puts its files, and masks as COCO polygons: the layout REFER reads.

REFER (`lichengunc/refer`, refer.py; reference/grounding.md §2) opens `<root>/<dataset>/refs(<split
by>).p` and `<root>/<dataset>/instances.json`, and images under `<root>/images/mscoco/images/
train2014/` by their `file_name`. Our own extras (depth, robot mask) sit beside the images, under
`images/mscoco/depth/` and `images/mscoco/ignore/`, named in the image record relative to the root.

    mask_polygons(mask)   # [[x1, y1, x2, y2, ...], ...] outer outlines, pixel-corner coordinates
"""

from __future__ import annotations

import numpy as np

DATASET = "refcoco"
SPLIT_BY = "unc"
REFS_PICKLE = f"refs({SPLIT_BY}).p"
IMAGE_DIR = "images/mscoco/images/train2014"
DEPTH_DIR = "images/mscoco/depth/train2014"
IGNORE_DIR = "images/mscoco/ignore/train2014"
PICKLE_PROTOCOL = 2  # RefCOCO's refs pickles were written by Python 2, which reads up to 2

# COCO's supercategory of each of our categories (COCO files cup, bottle and bowl under "kitchen",
# its sports ball under "sports").
SUPERCATEGORY = {
    "cup": "kitchen",
    "mug": "kitchen",
    "bottle": "kitchen",
    "can": "kitchen",
    "bowl": "kitchen",
    "plate": "kitchen",
    "ball": "sports",
    "box": "container",
    "block": "toy",
}

# Outline vertices may move this far (pixels) when an outline is simplified.
SIMPLIFY_PX = 0.75


def image_name(image_id: int, ext: str = "png") -> str:
    """COCO's train2014 file name of an image id: `COCO_train2014_<12-digit id>.<ext>`."""
    return f"COCO_train2014_{image_id:012d}.{ext}"


def ref_name(image_id: int, ann_id: int, ext: str = "png") -> str:
    """RefCOCO's `refs[].file_name`: the image's name with `_<ann id>` before the extension
    (consumers cut it at the last `_` to find the image)."""
    return f"COCO_train2014_{image_id:012d}_{ann_id}.{ext}"


# Directions along pixel edges, image axes (x right, y down): +x, +y, -x, -y.
_STEP = ((1, 0), (0, 1), (-1, 0), (0, -1))


def _edges(mask: np.ndarray) -> dict[tuple[int, int], list[int]]:
    """Every boundary edge of the mask's pixels as start corner -> directions out of it, each
    pixel walked clockwise on screen (top edge +x, right +y, bottom -x, left -y), so the inside
    is on the right of every edge."""
    padded = np.pad(mask.astype(bool), 1)
    inner = padded[1:-1, 1:-1]
    out: dict[tuple[int, int], list[int]] = {}
    # (neighbour offset (dy, dx), start corner offset (dx, dy), direction) per side of a pixel.
    sides = (((-1, 0), (0, 0), 0), ((0, 1), (1, 0), 1), ((1, 0), (1, 1), 2), ((0, -1), (0, 1), 3))
    h, w = inner.shape
    for (dy, dx), (cx, cy), direction in sides:
        neighbour = padded[1 + dy : 1 + dy + h, 1 + dx : 1 + dx + w]
        ys, xs = np.nonzero(inner & ~neighbour)
        for x, y in zip((xs + cx).tolist(), (ys + cy).tolist(), strict=True):
            out.setdefault((x, y), []).append(direction)
    return out


def _loops(mask: np.ndarray) -> list[list[tuple[int, int]]]:
    """Closed outlines along pixel edges, as their corners. Where two pixels touch only at a
    corner the walk turns right, keeping to its own pixel, so diagonal neighbours get outlines
    of their own. Each walk starts at the leftmost (then topmost) corner not yet walked: at most
    one outline still passes there (a pixel left of a corner shared by two would hold
    unwalked corners further left), so coming back to it closes the outline."""
    edges = _edges(mask)
    loops = []
    while edges:
        start = min(edges)
        corner, direction = start, edges[start][0]
        points: list[tuple[int, int]] = []
        while True:
            points.append(corner)
            ways = edges[corner]
            ways.remove(direction)
            if not ways:
                del edges[corner]
            dx, dy = _STEP[direction]
            corner = (corner[0] + dx, corner[1] + dy)
            if corner == start:
                break
            ways = edges[corner]
            direction = next(d for d in ((direction + 1) % 4, direction, (direction + 3) % 4)
                             if d in ways)  # fmt: skip
        loops.append(_corners(points))
    return loops


def _corners(points: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The loop's points without those in the middle of a straight run."""
    out = []
    n = len(points)
    for i, (x, y) in enumerate(points):
        (px, py), (nx, ny) = points[i - 1], points[(i + 1) % n]
        if (x - px) * (ny - y) - (y - py) * (nx - x) != 0:
            out.append((x, y))
    return out


def _area(loop: np.ndarray) -> float:
    """Shoelace area; positive for outer outlines (clockwise on screen), negative for holes."""
    x, y = loop[:, 0], loop[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def _simplify(chain: np.ndarray, tolerance: float) -> list[int]:
    """Indices of the chain's points kept by Douglas-Peucker (ends always kept)."""
    keep = [0, len(chain) - 1]
    stack = [(0, len(chain) - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        p, q = chain[a].astype(float), chain[b].astype(float)
        mid = chain[a + 1 : b].astype(float)
        d = q - p
        length = float(np.hypot(*d))
        if length == 0.0:
            dist = np.hypot(*(mid - p).T)
        else:
            dist = np.abs(d[0] * (mid[:, 1] - p[1]) - d[1] * (mid[:, 0] - p[0])) / length
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            keep.append(a + 1 + k)
            stack += [(a, a + 1 + k), (a + 1 + k, b)]
    return sorted(keep)


def _simplified(loop: np.ndarray, tolerance: float) -> np.ndarray:
    """The closed loop simplified, split at its first corner and the corner farthest from it."""
    far = int(np.argmax(np.hypot(*(loop - loop[0]).T)))
    first = loop[: far + 1]
    second = np.concatenate([loop[far:], loop[:1]])
    kept = [first[i] for i in _simplify(first, tolerance)]
    kept += [second[i] for i in _simplify(second, tolerance)[1:-1]]
    out = np.array(kept)
    return out if len(out) >= 3 and abs(_area(out)) > 0 else loop


def mask_polygons(mask: np.ndarray, tolerance: float = SIMPLIFY_PX) -> list[list[int]]:
    """COCO `segmentation` polygons of an (H, W) bool mask: one flat [x1, y1, x2, y2, ...] list
    of integer pixel-corner coordinates per 4-connected part, its outer outline only (holes,
    such as a mug handle's, are filled), simplified by `tolerance` pixels."""
    ys, xs = np.nonzero(mask)
    if len(ys) == 0:
        return []
    x0, y0 = int(xs.min()), int(ys.min())
    crop = np.asarray(mask)[y0 : int(ys.max()) + 1, x0 : int(xs.max()) + 1]
    out = []
    for corners in _loops(crop):
        loop = np.array(corners, dtype=np.int64)
        if len(loop) < 3 or _area(loop) <= 0:  # a hole's outline runs the other way round
            continue
        out.append([int(v) for v in (_simplified(loop, tolerance) + (x0, y0)).reshape(-1)])
    return out
