"""One RGB-D camera frame, as read from a scene folder (`rgb.png`, `depth.png`, `camera.json`).

Conventions, written once for the whole grounding package:
- image pixels: origin top-left, x right, y down; boxes XYXY floats in pixels;
- camera frame: OpenCV axes (x right, y down, z forward), metres;
- `T_world_from_camera` (4, 4) maps camera-frame points to world (metres, z up,
  origin at the robot base on the table surface).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from grounding.errors import GroundingError


@dataclass
class Frame:
    """rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no reading; K (3, 3) float64;
    T_world_from_camera (4, 4) float64; ignore (H, W) bool, True where the robot sees itself."""

    rgb: np.ndarray
    depth: np.ndarray
    K: np.ndarray
    T_world_from_camera: np.ndarray
    ignore: np.ndarray | None = None

    def __post_init__(self) -> None:
        h, w = self.rgb.shape[:2]
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3:
            raise GroundingError(f"rgb must be (H, W, 3), got {self.rgb.shape}.")
        if self.depth.shape != (h, w):
            raise GroundingError(
                f"depth image is {self.depth.shape[1]}x{self.depth.shape[0]} but rgb is {w}x{h}: "
                "they must be the same size."
            )
        if self.ignore is not None and self.ignore.shape != (h, w):
            raise GroundingError(f"ignore mask must be {w}x{h}, got {self.ignore.shape}.")

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return self.rgb.shape[1], self.rgb.shape[0]


def _read_image(path: Path) -> np.ndarray:
    if not path.is_file():
        raise GroundingError(f"{path} is missing.")
    try:
        with Image.open(path) as im:
            im.load()
            return np.asarray(im)
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise GroundingError(f"{path} is not a readable image ({exc}).") from exc


def read_camera(path: Path) -> tuple[np.ndarray, np.ndarray, float, tuple[int, int]]:
    """K (3, 3), T_world_from_camera (4, 4), depth_scale (metres per unit), (width, height)."""
    if not path.is_file():
        raise GroundingError(f"{path} is missing.")
    try:
        cam = json.loads(path.read_text())
        K = np.array(
            [[cam["fx"], 0.0, cam["cx"]], [0.0, cam["fy"], cam["cy"]], [0.0, 0.0, 1.0]], float
        )
        T = np.array(cam["T_world_from_camera"], float)
        if T.shape != (4, 4):
            raise ValueError("T_world_from_camera must be 4x4")
        return K, T, float(cam.get("depth_scale", 0.001)), (int(cam["width"]), int(cam["height"]))
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise GroundingError(f"{path} is not a valid camera.json ({exc}).") from exc


def load_frame(folder: str | Path) -> Frame:
    """Read `rgb.png`, `depth.png` (16-bit, depth_scale units), `camera.json`, `ignore.png`."""
    folder = Path(folder)
    if not folder.is_dir():
        raise GroundingError(f"scene folder {folder} does not exist.")
    K, T, scale, (w, h) = read_camera(folder / "camera.json")
    rgb = _read_image(folder / "rgb.png")
    if rgb.ndim == 2:
        rgb = np.repeat(rgb[..., None], 3, axis=2)
    rgb = np.ascontiguousarray(rgb[..., :3]).astype(np.uint8)
    depth_raw = _read_image(folder / "depth.png")
    if depth_raw.ndim != 2:
        raise GroundingError(f"{folder / 'depth.png'} must be a single-channel 16-bit image.")
    depth = depth_raw.astype(np.float32) * np.float32(scale)
    if rgb.shape[:2] != (h, w):
        raise GroundingError(
            f"{folder / 'rgb.png'} is {rgb.shape[1]}x{rgb.shape[0]}, camera.json says {w}x{h}."
        )
    ignore_path = folder / "ignore.png"
    ignore: np.ndarray | None = None
    if ignore_path.exists():
        mask = np.asarray(_read_image(ignore_path)) > 0
        ignore = np.asarray(mask.any(axis=2)) if mask.ndim == 3 else mask
    return Frame(rgb=rgb, depth=depth, K=K, T_world_from_camera=T, ignore=ignore)
