"""The sensor models of sim/sensor.py: depth noise as published for each sensor, dropout at
borders and in holes, quantisation, colour drift; the same frame for the same seed."""

from __future__ import annotations

import numpy as np
import pytest

from sim.camera import RenderedFrame
from sim.errors import SimError
from sim.sensor import SENSOR_NAMES, SENSORS, apply_sensor

W, H, FOCAL = 320, 240, 262.5


def _frame(depth: np.ndarray, rgb: np.ndarray | None = None) -> RenderedFrame:
    K = np.array([[FOCAL, 0, W / 2], [0, FOCAL, H / 2], [0, 0, 1.0]])
    colour = np.full((H, W, 3), 128, np.uint8) if rgb is None else rgb
    seg = np.zeros((H, W), np.int32)
    seg[:, W // 2 :] = 1
    ignore = np.zeros((H, W), bool)
    ignore[:10] = True
    return RenderedFrame(colour, depth.astype(np.float32), seg, ignore, K, np.eye(4))


def _wall(z: float) -> RenderedFrame:
    return _frame(np.full((H, W), z))


def _noise_sd(sensor: str, z: float) -> float:
    """Standard deviation (metres) of the depth error on a wall facing the camera at z, the
    outlier readings (off by centimetres, 0.1 to 0.2 %) left out with the outer 0.5 % each side."""
    depth = apply_sensor(_wall(z), sensor, 0).depth
    error = depth[depth > 0].astype(np.float64) - z
    lo, hi = np.percentile(error, [0.5, 99.5])
    return float(error[(error >= lo) & (error <= hi)].std())


def test_clean_is_the_render_itself() -> None:
    frame = _wall(1.0)
    assert apply_sensor(frame, "clean", 3) is frame


def test_the_same_seed_gives_the_same_frame_and_another_seed_another() -> None:
    frame = _frame(np.full((H, W), 1.0))
    a, b, c = (apply_sensor(frame, "d435", s) for s in (5, 5, 6))
    assert np.array_equal(a.depth, b.depth) and np.array_equal(a.rgb, b.rgb)
    assert not np.array_equal(a.depth, c.depth)


def test_ground_truth_is_left_as_rendered() -> None:
    frame = _wall(1.0)
    noisy = apply_sensor(frame, "kinect", 0)
    assert noisy.seg is frame.seg and noisy.ignore is frame.ignore
    assert noisy.K is frame.K and noisy.T_world_from_camera is frame.T_world_from_camera
    assert noisy.depth.dtype == np.float32 and noisy.rgb.dtype == np.uint8
    assert noisy.rgb.shape == frame.rgb.shape


def test_d435_noise_is_its_published_rms_error_and_grows_with_distance_squared() -> None:
    # Intel's RMS error z^2 * 0.08 px / (f b): 3.6 mm at 1 m for f = 447 px, b = 50 mm.
    assert _noise_sd("d435", 1.0) == pytest.approx(0.0036, rel=0.15)
    assert _noise_sd("d435", 2.0) / _noise_sd("d435", 1.0) == pytest.approx(4.0, rel=0.15)


def test_kinect_noise_follows_nguyen_et_al() -> None:
    # sigma = 1.2 mm + 1.9 mm (z - 0.4)^2, with disparity steps of 1/8 px on top: 2.9 mm depth
    # steps at 1 m add their own (1/sqrt(12) of a step) rounding error.
    for z in (1.0, 2.0):
        model = 0.0012 + 0.0019 * (z - 0.4) ** 2
        step = z * z / (8 * 580 * 0.075)
        assert _noise_sd("kinect", z) == pytest.approx(np.hypot(model, step / 12**0.5), rel=0.2)


def test_kinect_depth_lies_on_disparity_steps() -> None:
    m = SENSORS["kinect"].depth
    depth = apply_sensor(_wall(1.0), "kinect", 0).depth
    disparity = m.focal_px * m.baseline / depth[depth > 0].astype(np.float64)
    steps = disparity / m.disparity_step
    assert np.abs(steps - np.round(steps)).max() < 1e-3
    # Within 1 cm of the wall (outliers left out), about 2.9 mm apart.
    near = np.unique(depth[np.abs(depth - 1.0) < 0.01])
    assert 5 <= len(near) <= 8 and np.diff(near).min() == pytest.approx(0.0029, rel=0.05)


@pytest.mark.parametrize("sensor", ["d435", "kinect"])
def test_holes_are_a_few_percent_of_a_plain_wall(sensor: str) -> None:
    lost = float((apply_sensor(_wall(1.0), sensor, 0).depth == 0).mean())
    assert 0.005 < lost < 0.08


@pytest.mark.parametrize("sensor", ["d435", "kinect"])
def test_a_depth_edge_has_no_reading_on_it_and_a_shadow_beside_it(sensor: str) -> None:
    # A nearer block (0.8 m) in the middle of a wall at 1.2 m.
    depth = np.full((H, W), 1.2)
    depth[80:160, 120:200] = 0.8
    noisy = apply_sensor(_frame(depth), sensor, 0).depth
    assert (noisy[90:150, 119:121] == 0).all() and (noisy[90:150, 199:201] == 0).all()
    # The second viewpoint is to the right: the wall just left of the block is out of its sight,
    # f b (1 / 0.8 - 1 / 1.2) pixels wide.
    baseline = SENSORS[sensor].depth.baseline
    shadow = int(FOCAL * baseline * (1 / 0.8 - 1 / 1.2))
    assert shadow >= 4
    assert (noisy[90:150, 120 - shadow + 1 : 120] == 0).mean() > 0.95
    assert (noisy[90:150, 60:100] > 0).mean() > 0.9


def test_dark_surfaces_lose_more_readings() -> None:
    rgb = np.full((H, W, 3), 128, np.uint8)
    rgb[:, : W // 2] = 5
    noisy = apply_sensor(_frame(np.full((H, W), 1.0), rgb), "d435", 0).depth
    assert (noisy[:, : W // 2] == 0).mean() > (noisy[:, W // 2 :] == 0).mean() + 0.1


def test_colour_drifts_per_frame_and_is_noisy_per_pixel() -> None:
    frame = _wall(1.0)
    means = [apply_sensor(frame, "kinect", s).rgb.reshape(-1, 3).mean(axis=0) for s in range(4)]
    assert np.ptp(np.array(means), axis=0).max() > 3.0
    rgb = apply_sensor(frame, "d435", 0).rgb.astype(float)
    assert 0.5 < rgb[20:, :, 1].std() < 10.0


def test_an_unknown_sensor_names_the_choices() -> None:
    assert SENSOR_NAMES == ("clean", "d435", "kinect")
    with pytest.raises(SimError, match="clean, d435, kinect"):
        apply_sensor(_wall(1.0), "d455", 0)


def test_the_bench_command_knows_the_same_sensors() -> None:
    from app.commands.bench import SENSORS as BENCH_SENSORS

    assert BENCH_SENSORS == SENSOR_NAMES
