"""Per-scene seeds, object counts and splits: pure functions of the data-set seed and scene index,
so a set comes out the same whatever the number of workers."""

from __future__ import annotations

import hashlib

from sim.dataset.geometry import Obj

# Shares of images in train / val / test, in percent (RefCOCO's UNC split is about 85 / 7.5 / 7.5
# by images, reference/grounding.md §2; we keep a larger test set for testA / testB).
SPLIT_PERCENT = (("train", 80), ("val", 10), ("test", 10))


def _hash(*parts: object) -> int:
    digest = hashlib.sha256(":".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:8], "big")


def scene_seed(seed: int, index: int) -> int:
    """The simulator seed of scene `index` (0-based) of a data set made with `seed`."""
    return _hash("refground-scene", seed, index) % (2**31)


def object_count(seed: int, index: int, low: int, high: int) -> int:
    """How many objects scene `index` has, in low..high inclusive."""
    return low + _hash("refground-objects", seed, index) % (high - low + 1)


def image_split(scene_seed: int) -> str:
    """ "train", "val" or "test" for the image of a scene, by a hash of its simulator seed."""
    bucket, edge = _hash("refground-split", scene_seed) % 100, 0
    for name, percent in SPLIT_PERCENT:
        edge += percent
        if bucket < edge:
            return name
    return SPLIT_PERCENT[-1][0]


def ref_split(split: str, target: Obj, objects: list[Obj]) -> str:
    """A ref's split: the image's, except that test refs are "testA" when the target is the only
    object of its category and colour (appearance alone tells it), else "testB"."""
    if split != "test":
        return split
    same = [
        o for o in objects if (o["category"], o["color"]) == (target["category"], target["color"])
    ]
    return "testA" if len(same) == 1 else "testB"
