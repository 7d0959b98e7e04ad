"""An object's border where the depth sensor lost it.

A real RGB-D sensor gives no depth on a silhouette's border (mixed pixels at the depth jump, the
stereo shadow beside it: sim/sensor.py), and its noise hides an object's lowest centimetre in the
table's (what is within three standard deviations of the plane is table), so an object found
from its depth readings comes out a pixel or two short on every side (on d435 frames: 1.9 px on
the left, 2.0 at the top, 1.2 and 1.3 on the right and at the bottom; the median IoU with the
true box 0.88). The colour image still shows those pixels: a pixel next to an object that is
not above the table is the object's when its colour is nearer the object's than the table's
(and, where it has a depth reading, its hue too: a shadow is darker but keeps the table's hue),
up to `PerceptionConfig.border_px` pixels out. The box takes them in (median IoU 0.98 on
d435 frames); the mask, whose pixels make the object's points, does not. On clean frames the
boxes change by a row at an object's foot at most.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from grounding.frame import Frame
from grounding.perception.config import PerceptionConfig


def reach(
    frame: Frame, masks: list[np.ndarray], below: np.ndarray, unread: np.ndarray,
    table: np.ndarray, cfg: PerceptionConfig,
) -> list[np.ndarray]:  # fmt: skip
    """Each (H, W) bool mask (pixels above the table) grown over the adjacent pixels of `below`
    (not above the table, not the robot: so in no mask) whose colour is nearer the mask's
    median colour than `table` (3,) rgb, and, where the pixel has a depth reading (not in
    `unread`), whose chromaticity is nearer too (a shadow on the table is darker but keeps the
    table's hue); by at most cfg.border_px steps of 8-neighbours. Masks without such pixels
    are returned as they are."""
    if cfg.border_px == 0 or not masks:
        return masks
    h, w = below.shape
    rgb = frame.rgb.astype(np.float32)
    table = np.asarray(table, np.float32)
    out = []
    grow = cfg.border_px
    for mask in masks:
        ys, xs = np.nonzero(mask)
        if len(ys) == 0:
            out.append(mask)
            continue
        y0, y1 = max(ys.min() - grow, 0), min(ys.max() + grow + 1, h)
        x0, x1 = max(xs.min() - grow, 0), min(xs.max() + grow + 1, w)
        window = (slice(y0, y1), slice(x0, x1))
        pixels = rgb[window]
        own = np.median(rgb[ys, xs], axis=0)
        nearer = _nearer(pixels, own, table)
        hue = _nearer(_chroma(pixels), _chroma(own), _chroma(table))
        allowed = below[window] & nearer & (unread[window] | hue)
        part = mask[window]
        grown = part.copy()
        for _ in range(grow):
            ring = ndimage.binary_dilation(grown, structure=np.ones((3, 3), bool)) & allowed
            if not (ring & ~grown).any():
                break
            grown |= ring
        if grown.sum() == part.sum():
            out.append(mask)
            continue
        full = mask.copy()
        full[window] = grown
        out.append(full)
    return out


def _chroma(rgb: np.ndarray) -> np.ndarray:
    """rgb / (r + g + b + 15), as segmentation compares colours: a shadow keeps the table's."""
    return rgb / (rgb.sum(axis=-1, keepdims=True) + np.float32(15.0))


def _nearer(pixels: np.ndarray, own: np.ndarray, table: np.ndarray) -> np.ndarray:
    """(h, w) bool: the (h, w, 3) pixels nearer `own` than `table` (Euclidean)."""
    return np.linalg.norm(pixels - own, axis=2) < np.linalg.norm(pixels - table, axis=2)
