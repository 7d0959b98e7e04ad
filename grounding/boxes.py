"""Box codes: boxes as the networks see them, normalised by the image or by a set of candidates.

Boxes are XYXY in pixels (reference/grounding.md §1c); the code is
`[x1/W, y1/H, x2/W, y2/H, area/(W*H)]`, and the whole image is `[0, 0, 1, 1, 1]`.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from grounding.errors import GroundingError

IMAGE_BOX_CODE = (0.0, 0.0, 1.0, 1.0, 1.0)


def check_boxes(boxes: np.ndarray) -> None:
    """Raise unless every row of (N, 4) `boxes` is XYXY with x2 > x1 and y2 > y1."""
    if bool(((boxes[:, 2] <= boxes[:, 0]) | (boxes[:, 3] <= boxes[:, 1])).any()):
        raise GroundingError(f"boxes must be XYXY with x2 > x1 and y2 > y1, got {boxes.tolist()}.")


def _as_boxes(boxes: Tensor | np.ndarray) -> Tensor:
    t = np.asarray(boxes, dtype=np.float32).reshape(-1, 4)
    check_boxes(t)
    return torch.as_tensor(t)


def code_in_frame(boxes: np.ndarray, x0: float, y0: float, w: float, h: float) -> np.ndarray:
    """(N, 5) float32 code of (N, 4) float32 XYXY boxes in the frame at (x0, y0) of size w x h:
    `[(x1-x0)/w, (y1-y0)/h, (x2-x0)/w, (y2-y0)/h, area/(w*h)]`, in numpy (small sets, where
    torch's per-operation overhead dominates)."""
    area = (boxes[:, 2] - boxes[:, 0]) * (boxes[:, 3] - boxes[:, 1])
    origin = np.array([x0, y0, x0, y0], dtype=np.float32)
    scale = np.array([w, h, w, h], dtype=np.float32)
    return np.concatenate([(boxes - origin) / scale, (area / np.float32(w * h))[:, None]], axis=1)


def _code(boxes: Tensor, x0: float, y0: float, w: float, h: float) -> Tensor:
    return torch.from_numpy(code_in_frame(boxes.numpy(), x0, y0, w, h))


def box_code(boxes: Tensor | np.ndarray, width: float, height: float) -> Tensor:
    """(N, 5) float32 `[x1/W, y1/H, x2/W, y2/H, area/(W*H)]` of (N, 4) XYXY pixel boxes."""
    if width <= 0 or height <= 0:
        raise GroundingError(f"image size must be positive, got {width}x{height}.")
    return _code(_as_boxes(boxes), 0.0, 0.0, float(width), float(height))


def union_box(boxes: Tensor | np.ndarray) -> Tensor:
    """(4,) the smallest XYXY box holding all of (N, 4) boxes, N >= 1."""
    t = _as_boxes(boxes)
    if len(t) == 0:
        raise GroundingError("union_box needs at least one box.")
    return torch.cat([t[:, :2].min(dim=0).values, t[:, 2:].max(dim=0).values])


def relative_code(boxes: Tensor | np.ndarray, union: Tensor | np.ndarray) -> Tensor:
    """(N, 5) box code of (N, 4) boxes inside `union` (4,), as INGRESS normalises by the union
    of the selected candidates (reference/grounding.md §3): the union itself is [0, 0, 1, 1, 1]."""
    u = _as_boxes(union)[0]
    return _code(_as_boxes(boxes), float(u[0]), float(u[1]), float(u[2] - u[0]), float(u[3] - u[1]))


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU (N, M) of XYXY boxes a (N, 4) and b (M, 4)."""
    a, b = np.asarray(a, float).reshape(-1, 4), np.asarray(b, float).reshape(-1, 4)
    x1 = np.maximum(a[:, None, 0], b[None, :, 0])
    y1 = np.maximum(a[:, None, 1], b[None, :, 1])
    x2 = np.minimum(a[:, None, 2], b[None, :, 2])
    y2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(area_a[:, None] + area_b[None, :] - inter, 1e-9)
