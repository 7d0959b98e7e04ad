"""One RGB-D camera frame, as read from a scene folder (`rgb.png`, `depth.png`, `camera.json`).

Conventions, written once for the whole grounding package:
- image pixels: origin top-left, x right, y down; boxes XYXY floats in pixels;
- camera frame: OpenCV axes (x right, y down, z forward), metres;
- `T_world_from_camera` (4, 4) maps camera-frame points to world (metres, z up,
  origin at the robot base on the table surface).
"""

from __future__ import annotations

import json
import math
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from PIL import Image, UnidentifiedImageError

from grounding.errors import GroundingError


@dataclass
class Frame:
    """rgb (H, W, 3) uint8; depth (H, W) float32 metres, 0 = no reading, or None for an RGB
    image without depth (a photograph: grounded from given boxes only); K (3, 3) float64;
    T_world_from_camera (4, 4) float64; ignore (H, W) bool, True where the robot sees itself."""

    rgb: np.ndarray
    depth: np.ndarray | None
    K: np.ndarray
    T_world_from_camera: np.ndarray
    ignore: np.ndarray | None = None

    def __post_init__(self) -> None:
        h, w = self.rgb.shape[:2]
        if self.rgb.ndim != 3 or self.rgb.shape[2] != 3:
            raise GroundingError(f"rgb must be (H, W, 3), got {self.rgb.shape}.")
        if self.depth is not None and self.depth.shape != (h, w):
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


# Pillow modes by what they hold: 8 bits per channel (read as colour), 16-bit single channel.
EIGHT_BIT_MODES = frozenset({"1", "L", "LA", "P", "PA", "RGB", "RGBA", "RGBX"})
DEPTH_MODES = frozenset({"I;16", "I;16L", "I;16B", "I;16N", "I"})


def _read_image(
    path: Path, size: tuple[int, int] | None = None, modes: frozenset[str] | None = None,
    need: str = "",
) -> np.ndarray:  # fmt: skip
    """The image's pixels; GroundingError when it is missing or unreadable, when its header
    claims more pixels than Pillow's decompression-bomb limit, when size (width, height) is
    given and differs (checked before decoding), or when its Pillow mode is not one of modes
    (need: what it must be, for the message). 8-bit colour modes are converted to RGB."""
    if not path.is_file():
        raise GroundingError(f"{path} is missing.")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as im:
                if size is not None and im.size != size:
                    raise GroundingError(
                        f"{path} is {im.size[0]}x{im.size[1]}, camera.json says "
                        f"{size[0]}x{size[1]}."
                    )
                if modes is not None and im.mode not in modes:
                    raise GroundingError(f"{path} must be {need}; it is a {im.mode} image.")
                im.load()
                if modes == EIGHT_BIT_MODES:
                    return np.asarray(im.convert("RGB"))
                return np.asarray(im)
    except (Image.DecompressionBombError, Image.DecompressionBombWarning) as exc:
        raise GroundingError(f"{path} claims more pixels than an image may have ({exc}).") from exc
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        if isinstance(exc, GroundingError):
            raise
        raise GroundingError(f"{path} is not a readable image ({exc}).") from exc


RIGID_TOLERANCE = 1e-4  # how far T's rotation may be from orthonormal (camera.json rounds to 1e-8)


def _camera_problem(cam: object) -> str | None:
    """What is wrong with a camera.json object, or None: sizes positive integers, numbers finite,
    focal lengths positive, the principal point inside the image, T_world_from_camera a rigid
    4x4 transform (orthonormal rotation with determinant +1, last row 0 0 0 1)."""
    if not isinstance(cam, dict):
        return "it must be a JSON object"
    missing = [k for k in ("width", "height", "fx", "fy", "cx", "cy", "T_world_from_camera")
               if k not in cam]  # fmt: skip
    if missing:
        return f"it lacks {', '.join(missing)}"
    for key in ("width", "height"):
        value = cam[key]
        if isinstance(value, bool) or not isinstance(value, int) or value < 1:
            return f"{key} must be a positive whole number of pixels, got {value!r}"
    for key in ("fx", "fy", "cx", "cy", "depth_scale"):
        value = cam.get(key, 0.001)
        if isinstance(value, bool) or not isinstance(value, int | float):
            return f"{key} must be a number, got {value!r}"
        if not math.isfinite(value):
            return f"{key} must be a finite number, got {value!r}"
    for key in ("fx", "fy", "depth_scale"):
        if cam.get(key, 0.001) <= 0:
            return f"{key} must be positive, got {cam[key]!r}"
    if not (0 <= cam["cx"] <= cam["width"] and 0 <= cam["cy"] <= cam["height"]):
        return (
            f"the principal point ({cam['cx']}, {cam['cy']}) lies outside the "
            f"{cam['width']}x{cam['height']} image"
        )
    try:
        T = np.array(cam["T_world_from_camera"], dtype=float)
    except (TypeError, ValueError):
        return "T_world_from_camera must be a 4x4 array of numbers"
    if T.shape != (4, 4):
        return f"T_world_from_camera must be 4x4, got shape {'x'.join(map(str, T.shape))}"
    if not np.all(np.isfinite(T)):
        return "T_world_from_camera holds a number that is not finite"
    R = T[:3, :3]
    if (
        not np.allclose(T[3], (0.0, 0.0, 0.0, 1.0), atol=RIGID_TOLERANCE)
        or not np.allclose(R.T @ R, np.eye(3), atol=RIGID_TOLERANCE)
        or np.linalg.det(R) <= 0
    ):
        return (
            "T_world_from_camera is not a rigid transform (a rotation, a translation and "
            "a last row 0 0 0 1)"
        )
    return None


def read_camera(path: Path) -> tuple[np.ndarray, np.ndarray, float, tuple[int, int]]:
    """K (3, 3), T_world_from_camera (4, 4), depth_scale (metres per unit), (width, height);
    GroundingError naming the file and what is wrong when `_camera_problem` finds something."""
    if not path.is_file():
        raise GroundingError(f"{path} is missing.")
    try:
        cam = json.loads(path.read_bytes())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise GroundingError(f"{path} is not a valid camera.json ({exc}).") from exc
    problem = _camera_problem(cam)
    if problem is not None:
        raise GroundingError(f"{path} is not a valid camera.json: {problem}.")
    K = np.array([[cam["fx"], 0.0, cam["cx"]], [0.0, cam["fy"], cam["cy"]], [0.0, 0.0, 1.0]])
    T = np.array(cam["T_world_from_camera"], float)
    return K, T, float(cam.get("depth_scale", 0.001)), (int(cam["width"]), int(cam["height"]))


def load_frame(folder: str | Path) -> Frame:
    """Read `rgb.png`, `depth.png` (16-bit, depth_scale units), `camera.json`, `ignore.png`."""
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise GroundingError(
            f"{folder} is a file; a scene is a folder with rgb.png, depth.png and camera.json."
        )
    if not folder.is_dir():
        raise GroundingError(f"scene folder {folder} does not exist.")
    K, T, scale, (w, h) = read_camera(folder / "camera.json")
    rgb = _read_image(folder / "rgb.png", (w, h), EIGHT_BIT_MODES, "an 8-bit colour image")
    rgb = np.ascontiguousarray(rgb[..., :3]).astype(np.uint8)
    depth_raw = _read_image(
        folder / "depth.png", (w, h), DEPTH_MODES, "a 16-bit single-channel image (depth units)"
    )
    depth = depth_raw.astype(np.float32) * np.float32(scale)
    ignore_path = folder / "ignore.png"
    ignore: np.ndarray | None = None
    if ignore_path.exists():
        mask = np.asarray(_read_image(ignore_path, (w, h))) > 0
        ignore = np.asarray(mask.any(axis=2)) if mask.ndim == 3 else mask
    return Frame(rgb=rgb, depth=depth, K=K, T_world_from_camera=T, ignore=ignore)
