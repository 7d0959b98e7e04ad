"""The one function that turns an RGB-D image and boxes into network inputs (training = inference).

Each box becomes a square RGB + depth crop around it with some context, resized with
antialiasing to S x S, plus a geometry vector: the box code and, from the depth image, the
box's metric width, height, depth and camera-frame position, so that "small" / "large" /
"closest" / "near" are learnable.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from torch import Tensor

from grounding.boxes import box_code
from grounding.config import CROP_SIZE
from grounding.errors import GroundingError

# Square crop side = longest box side * (1 + 2 * CONTEXT_PAD): some table around the object.
CONTEXT_PAD = 0.15
# geom layout: box code (5), then the box's metric width and height, its depth, and the camera-
# frame x (right) and y (down) of its centre at that depth, metres; zeros without depth.
GEOM_DIM = 10
# The object's depth is this percentile of the valid depths inside its box. The median was
# measured nearest the depth of the object's centre on generated scenes (1.9 cm spread, against
# 2.1 cm for the 30th percentile), and gives distances between objects within 1.5 cm.
DEPTH_PERCENTILE = 50.0
# Depth channel: (depth - box depth) / DEPTH_SPAN, clipped to +-3; 0 where there is no reading.
DEPTH_SPAN = 0.1


def image_box(width: int, height: int) -> np.ndarray:
    """(1, 4) the whole image as a box, for the whole-image context feature."""
    return np.array([[0.0, 0.0, float(width), float(height)]], dtype=np.float32)


def region_inputs(
    rgb: np.ndarray,
    depth: np.ndarray,
    K: np.ndarray,
    boxes: np.ndarray,
    size: int = CROP_SIZE,
) -> tuple[Tensor, Tensor]:
    """Network inputs for (N, 4) XYXY pixel boxes of one frame.

    rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no reading (all zeros for RGB-only
    images); K (3, 3) intrinsics. Returns crops (N, 4, S, S) float32 (RGB scaled to [-1, 1],
    then the depth channel) and geom (N, GEOM_DIM) float32.
    """
    boxes = np.asarray(boxes, dtype=np.float32).reshape(-1, 4)
    h, w = depth.shape
    if rgb.shape[:2] != (h, w):
        raise GroundingError(f"rgb is {rgb.shape[1]}x{rgb.shape[0]} but depth is {w}x{h}.")
    codes = box_code(boxes, w, h)
    image = torch.tensor(rgb[..., :3]).permute(2, 0, 1).float() / 127.5 - 1.0
    depth_t = torch.tensor(depth, dtype=torch.float32)
    crops = torch.zeros(len(boxes), 4, size, size)
    metric = torch.zeros(len(boxes), 5)
    fx, fy, px, py = float(K[0][0]), float(K[1][1]), float(K[0][2]), float(K[1][2])
    for i, (x1, y1, x2, y2) in enumerate(boxes.tolist()):
        z = _box_depth(depth_t, x1, y1, x2, y2)
        cx, cy = 0.5 * (x1 + x2), 0.5 * (y1 + y2)
        if z > 0:
            size_m = [(x2 - x1) * z / fx, (y2 - y1) * z / fy]
            metric[i] = torch.tensor([*size_m, z, (cx - px) * z / fx, (cy - py) * z / fy])
        side = max(x2 - x1, y2 - y1) * (1.0 + 2.0 * CONTEXT_PAD)
        left, top = int(round(cx - side / 2)), int(round(cy - side / 2))
        n = max(1, int(round(side)))
        window = torch.zeros(4, n, n)
        sx0, sy0 = max(left, 0), max(top, 0)
        sx1, sy1 = min(left + n, w), min(top + n, h)
        if sx1 > sx0 and sy1 > sy0:
            patch = window[:, sy0 - top : sy1 - top, sx0 - left : sx1 - left]
            patch[:3] = image[:, sy0:sy1, sx0:sx1]
            d = depth_t[sy0:sy1, sx0:sx1]
            if z > 0:
                patch[3] = torch.where(d > 0, ((d - z) / DEPTH_SPAN).clamp(-3.0, 3.0), 0.0)
        crops[i] = F.interpolate(
            window[None],
            size=(size, size),
            mode="bilinear",
            align_corners=False,
            antialias=n > size,
        )[0]
    return crops, torch.cat([codes, metric], dim=1)


def _box_depth(depth: Tensor, x1: float, y1: float, x2: float, y2: float) -> float:
    """The DEPTH_PERCENTILE of the valid depths inside the box, metres; 0 without any."""
    h, w = depth.shape
    c0, r0 = max(int(x1), 0), max(int(y1), 0)
    c1, r1 = min(int(np.ceil(x2)), w), min(int(np.ceil(y2)), h)
    d = depth[r0:r1, c0:c1]
    d = d[d > 0]
    if d.numel() == 0:
        return 0.0
    k = max(1, int(round(DEPTH_PERCENTILE / 100.0 * d.numel())))
    return float(d.kthvalue(k).values)
