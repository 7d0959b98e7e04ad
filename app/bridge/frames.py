"""Simulated camera frames as the grounding package sees them (the one place sim meets grounding).

frame, record = render_seed(3, objects=8)   # what `refground scene --seed 3` would write
"""

from __future__ import annotations

import numpy as np

from grounding import Frame
from sim.camera import CameraConfig, RenderedFrame, render, scene_record
from sim.io import DEPTH_SCALE
from sim.scene import SceneConfig
from sim.world import World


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
