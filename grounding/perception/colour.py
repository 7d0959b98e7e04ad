"""A frame's colours as the networks were trained to see them: the camera's white balance and
exposure undone against the table.

A real camera's white balance and exposure drift from frame to frame (sim/sensor.py draws both),
and the networks, trained on frames of one fixed light, then read a purple ball as blue. The
table is the one surface every frame shows, and its colour does not change: each channel is
scaled so that the table's median colour becomes `PerceptionConfig.table_colour`, the colour it
has in the frames the networks were trained on (a frame whose table already has it is left
exactly as it is). A robot with another table sets `table_colour` to what that table looks like
with the camera's white balance locked, or None to read colours as they come.

    frame, gains = balance(frame, cfg)   # gains (3,) per channel, or None when left as it was
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from grounding.frame import Frame
from grounding.perception import geometry
from grounding.perception.config import PerceptionConfig


def table_pixels(frame: Frame, cfg: PerceptionConfig) -> np.ndarray | None:
    """(H, W) bool of the pixels on the table plane (within cfg.table_band of it, not the robot),
    or None when the frame has no depth or too little table (under cfg.min_table_fraction)."""
    if not geometry.has_depth(frame, cfg):
        return None
    valid = geometry.valid_depth(frame, cfg)
    plane = geometry.fit_table(frame, valid, cfg)
    table = valid & (np.abs(geometry.heights(frame, plane)) < cfg.table_band)
    if frame.ignore is not None:
        table &= ~frame.ignore
    return table if table.mean() >= cfg.min_table_fraction else None


def balance(frame: Frame, cfg: PerceptionConfig) -> tuple[Frame, np.ndarray | None]:
    """The frame with each colour channel scaled so that the table's median colour is
    cfg.table_colour, and the gains; the frame itself and None when there is no reference
    colour, no table to read, or the table is already that colour. Gains are limited to
    1 / cfg.max_gain .. cfg.max_gain: a table further off than that is another table, and
    scaling it would only distort the objects' colours."""
    if cfg.table_colour is None:
        return frame, None
    table = table_pixels(frame, cfg)
    if table is None:
        return frame, None
    seen = np.median(frame.rgb[table], axis=0).astype(np.float64)
    gains = np.asarray(cfg.table_colour, np.float64) / np.maximum(seen, 1.0)
    if np.allclose(gains, 1.0, atol=0.5 / 255.0) or not (
        np.all(gains <= cfg.max_gain) and np.all(gains >= 1.0 / cfg.max_gain)
    ):
        return frame, None
    rgb = np.clip(np.rint(frame.rgb * gains), 0, 255).astype(np.uint8)
    return replace(frame, rgb=rgb), gains
