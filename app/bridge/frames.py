"""Simulated camera frames as the grounding package sees them (the one place sim meets grounding).

frame, record = render_seed(3, objects=8)   # what `refground scene --seed 3` would write
evaluate(cfg, frames=sensor_frames("d435"))  # an evaluation's images as a D435 gives them
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from grounding import Frame
from sim.camera import CameraConfig, RenderedFrame, render, scene_record
from sim.io import DEPTH_SCALE
from sim.scene import SceneConfig
from sim.sensor import apply_sensor, check_sensor
from sim.world import World

if TYPE_CHECKING:
    from grounding.evaluate import FrameSource


def to_frame(rendered: RenderedFrame) -> Frame:
    """grounding's Frame of a rendered frame, depth quantised to depth.png's millimetres so an
    in-memory scene grounds exactly as its folder written by `refground scene` does."""
    depth_mm = np.clip(np.round(rendered.depth / DEPTH_SCALE), 0, 65535)
    return Frame(
        rgb=np.ascontiguousarray(rendered.rgb),
        depth=(depth_mm * DEPTH_SCALE).astype(np.float32),
        K=np.asarray(rendered.K, dtype=np.float64),
        T_world_from_camera=np.asarray(rendered.T_world_from_camera, dtype=np.float64),
        ignore=np.asarray(rendered.ignore, dtype=bool),
    )


def render_seed(seed: int, objects: int = 8, cam: CameraConfig | None = None) -> tuple[Frame, dict]:
    """Render scene `seed` with `objects` objects (arm in view, as `refground scene` does) in
    memory: the grounding Frame and the scene.json dict (ground truth, for gt boxes and tests)."""
    with World(SceneConfig(seed=seed, objects=objects), robot=True) as world:
        rendered = render(world, cam or CameraConfig())
        record = scene_record(world, rendered)
    return to_frame(rendered), record


def sensor_frames(sensor: str) -> FrameSource:
    """The evaluation's frame source that gives each data-set image as `sensor` would
    (sim/sensor.py; "clean": as stored), its noise seeded by the image id so that runs repeat;
    depth quantised to millimetres again, as depth.png would store it."""
    from grounding.data import Record
    from grounding.evaluate import FrameSource, frame_of

    if check_sensor(sensor) == "clean":
        return FrameSource()

    def read(image: Record, depth: bool) -> Frame:
        frame = frame_of(image, depth)
        h, w = frame.rgb.shape[:2]
        stored = np.zeros((h, w), np.float32) if frame.depth is None else frame.depth
        ignore = np.zeros((h, w), bool) if frame.ignore is None else frame.ignore
        seg = np.zeros((h, w), np.int32)  # the sensor model reads no ground truth
        clean = RenderedFrame(frame.rgb, stored, seg, ignore, frame.K, frame.T_world_from_camera)
        noisy = to_frame(apply_sensor(clean, sensor, int(image["id"])))
        return Frame(noisy.rgb, None if frame.depth is None else noisy.depth, frame.K,
                     frame.T_world_from_camera, frame.ignore)  # fmt: skip

    return FrameSource(sensor, read)
