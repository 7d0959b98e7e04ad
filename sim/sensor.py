"""Colour and depth as a real RGB-D sensor gives them, from a clean render: `apply_sensor(frame,
"d435", seed)`. The ground truth (seg, ignore, K, pose) is left as rendered.

Depth. Axial noise sigma(z) = sigma0 + k (z - z0)^2, spatially correlated over a few pixels (both
sensors match image patches: a stereo window, a speckle-pattern window); readings lost where the
second viewpoint (the right imager, the projector) cannot see the point, a band of
f b (1/z_near - 1/z_far) pixels left of every nearer edge; readings lost within `edge_px` of a
depth jump (mixed pixels); small holes scattered over the image and on dark (IR-absorbing)
surfaces; a few outlier readings (speckle); depth quantised in disparity.
- RealSense D435 (Intel's D400 Series datasheet; Grunnet-Jepsen et al., "Tuning depth cameras for
  best performance", Intel 2019): RMS error = z^2 * subpixel / (f * b) with subpixel 0.08 px,
  baseline b = 50 mm, f = 424 / tan(87 deg / 2) = 447 px at the recommended 848x480: 3.6 mm at
  1 m, 14 mm at 2 m (0.7 %, within the datasheet's "< 2 % at 2 m"); depth unit 1 mm.
- Kinect v1 (Nguyen, Izadi, Lovell, "Modeling Kinect sensor noise for improved 3D reconstruction
  and tracking", 3DIMPVT 2012): sigma_z = 1.2 mm + 1.9 mm (z - 0.4)^2 (z in metres) for surfaces
  within 60 deg of facing the camera; projector baseline 75 mm, IR focal length 580 px and
  disparity in steps of 1/8 px (Khoshelham and Elberink, Sensors 12(2), 2012): depth steps of
  z^2 / (8 * 580 * 0.075) = 2.9 mm at 1 m.
The hole and outlier rates, edge widths and dark-surface dropout are our estimates of what such
frames show at 1 m indoors (no datasheet gives them).

Colour. Per frame: white-balance gains per channel and an exposure gain (log-normal), a gamma
drift; per pixel: shot and read noise; a slight blur (demosaicing); JPEG compression at the
quality a recording or a ROS compressed image topic uses (Pillow's encoder). These are estimates
of a consumer camera's behaviour, not published figures.
"""

from __future__ import annotations

import io
from dataclasses import dataclass, replace

import numpy as np
from PIL import Image
from scipy import ndimage

from sim.camera import RenderedFrame
from sim.errors import SimError


@dataclass(frozen=True)
class DepthModel:
    """Depth noise and dropout (metres, pixels; rates are fractions of pixels)."""

    sigma0: float
    k: float  # sigma(z) = sigma0 + k (z - z0)^2
    z0: float
    correlation_px: float  # Gaussian blur of the noise field; renormalised to unit variance
    baseline: float  # metres from the reference view to the second one (to its right)
    disparity_step: float  # quantisation of focal_px b / z, pixels; 0: depth unit only
    focal_px: float  # the depth imager's own focal length, pixels (for the disparity steps)
    edge_px: int  # readings lost on each side of a depth jump
    edge_jump: float  # metres between neighbours that make a jump
    hole_rate: float  # pixels lost in small round holes
    hole_radius: float  # pixels
    dark_level: float  # mean rgb / 255 below which the return is weak
    dark_dropout: float  # chance a weak-return pixel has no reading
    outlier_rate: float  # readings off by outlier_sigma (speckle)
    outlier_sigma: float


@dataclass(frozen=True)
class ColourModel:
    """Colour drift (per frame), noise (per pixel, 8-bit units) and compression."""

    white_balance: float  # sd of the log gain of each channel
    exposure: float  # sd of the log gain of all channels
    gamma: float  # sd of the gamma exponent about 1
    read_noise: float  # sd, 8-bit units
    shot_noise: float  # variance per unit of signal, 8-bit units
    blur_px: float
    jpeg_quality: int


@dataclass(frozen=True)
class SensorModel:
    name: str
    depth: DepthModel
    colour: ColourModel


SENSORS: dict[str, SensorModel] = {
    "d435": SensorModel(
        "d435",
        DepthModel(
            sigma0=0.0,
            k=0.08 / (447.0 * 0.050),
            z0=0.0,
            correlation_px=1.5,
            baseline=0.050,
            disparity_step=0.0,
            focal_px=447.0,
            edge_px=1,
            edge_jump=0.02,
            hole_rate=0.01,
            hole_radius=1.5,
            dark_level=0.08,
            dark_dropout=0.3,
            outlier_rate=0.001,
            outlier_sigma=0.05,
        ),
        ColourModel(
            white_balance=0.05,
            exposure=0.1,
            gamma=0.05,
            read_noise=2.0,
            shot_noise=0.05,
            blur_px=0.5,
            jpeg_quality=90,
        ),
    ),
    "kinect": SensorModel(
        "kinect",
        DepthModel(
            sigma0=0.0012,
            k=0.0019,
            z0=0.4,
            correlation_px=2.0,
            baseline=0.075,
            disparity_step=1.0 / 8.0,
            focal_px=580.0,
            edge_px=1,
            edge_jump=0.02,
            hole_rate=0.02,
            hole_radius=2.0,
            dark_level=0.1,
            dark_dropout=0.5,
            outlier_rate=0.002,
            outlier_sigma=0.05,
        ),
        ColourModel(
            white_balance=0.08,
            exposure=0.15,
            gamma=0.08,
            read_noise=3.0,
            shot_noise=0.1,
            blur_px=0.8,
            jpeg_quality=75,
        ),
    ),
}
SENSOR_NAMES = ("clean", *SENSORS)


def check_sensor(name: str) -> str:
    """The name, or SimError naming the choices."""
    if name not in SENSOR_NAMES:
        raise SimError(f"unknown sensor {name!r}: choose one of {', '.join(SENSOR_NAMES)}.")
    return name


def apply_sensor(frame: RenderedFrame, name: str, seed: int) -> RenderedFrame:
    """The frame as sensor `name` gives it, the same for the same seed; "clean" returns it as is."""
    if check_sensor(name) == "clean":
        return frame
    model = SENSORS[name]
    rng = np.random.default_rng([seed, SENSOR_NAMES.index(name)])
    depth = _depth(frame, model.depth, rng)
    rgb = _colour(frame.rgb, model.colour, rng)
    return replace(frame, rgb=rgb, depth=depth)


def _shadow(depth: np.ndarray, f: float, baseline: float) -> np.ndarray:
    """(H, W) bool: pixels the second viewpoint, `baseline` to the right, cannot see. A pixel at
    column u lands at u - f b / z there; it is hidden when a pixel to its right lands left of it."""
    h, w = depth.shape
    seen = depth > 0
    u2 = np.where(
        seen, np.arange(w, dtype=np.float64) - f * baseline / np.where(seen, depth, 1.0), np.inf
    )
    # Smallest landing column of the pixels strictly to the right of each pixel.
    right = np.minimum.accumulate(u2[:, ::-1], axis=1)[:, ::-1]
    right = np.concatenate([right[:, 1:], np.full((h, 1), np.inf)], axis=1)
    return seen & (right < u2 - 0.5)


def _depth(frame: RenderedFrame, m: DepthModel, rng: np.random.Generator) -> np.ndarray:
    """Noisy, quantised depth with holes (metres, 0 = no reading)."""
    z = frame.depth.astype(np.float64)
    seen = z > 0
    field = ndimage.gaussian_filter(rng.standard_normal(z.shape), m.correlation_px)
    field /= field.std()
    noisy = z + field * (m.sigma0 + m.k * (z - m.z0) ** 2)
    outlier = rng.random(z.shape) < m.outlier_rate
    noisy[outlier] += rng.normal(0.0, m.outlier_sigma, int(outlier.sum()))
    if m.disparity_step > 0:
        fb, step = m.focal_px * m.baseline, m.disparity_step
        disparity = np.round(fb / np.where(seen, noisy, 1.0) / step) * step
        noisy = fb / np.maximum(disparity, step)
    # The shadow is where the render's own rays cannot be seen from the second viewpoint.
    lost = ~seen | _shadow(frame.depth, float(frame.K[0, 0]), m.baseline)
    jump = np.zeros(z.shape, bool)
    jump[:, 1:] |= np.abs(np.diff(z, axis=1)) > m.edge_jump
    jump[1:, :] |= np.abs(np.diff(z, axis=0)) > m.edge_jump
    if m.edge_px > 0:
        lost |= ndimage.binary_dilation(jump, iterations=m.edge_px)
    centres = rng.random(z.shape) < m.hole_rate / (np.pi * m.hole_radius**2)
    disk = _disk(m.hole_radius)
    lost |= ndimage.binary_dilation(centres, structure=disk)
    dark = frame.rgb.mean(axis=2) < 255.0 * m.dark_level
    lost |= dark & (rng.random(z.shape) < m.dark_dropout)
    return np.where(lost | (noisy <= 0), 0.0, noisy).astype(np.float32)


def _disk(radius: float) -> np.ndarray:
    r = int(np.ceil(radius))
    y, x = np.mgrid[-r : r + 1, -r : r + 1]
    return np.asarray(x * x + y * y <= radius * radius)


def _colour(rgb: np.ndarray, m: ColourModel, rng: np.random.Generator) -> np.ndarray:
    """Drifted, noisy, blurred and JPEG-compressed colour, (H, W, 3) uint8."""
    gains = np.exp(rng.normal(0.0, m.white_balance, 3) + rng.normal(0.0, m.exposure))
    gamma = 1.0 + rng.normal(0.0, m.gamma)
    value = 255.0 * (rgb / 255.0) ** gamma * gains
    value = ndimage.gaussian_filter(value, (m.blur_px, m.blur_px, 0.0))
    sd = np.sqrt(m.read_noise**2 + m.shot_noise * np.clip(value, 0.0, None))
    value = value + sd * rng.standard_normal(value.shape)
    image = Image.fromarray(np.clip(np.rint(value), 0, 255).astype(np.uint8), "RGB")
    buffer = io.BytesIO()
    image.save(buffer, "JPEG", quality=m.jpeg_quality)
    return np.asarray(Image.open(buffer).convert("RGB"))
