"""What perception undoes of a real sensor before the networks see a frame, on real rendered
scenes through the sensor model: the white balance and exposure (the table back to the colour
the networks were trained with) and the silhouette's border the depth lost (the proposal's box
over it). Clean frames must come through both exactly as they are."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from app.bridge.frames import to_frame
from grounding import box_iou
from grounding.perception import PerceptionConfig, balance, propose
from grounding.perception.colour import table_pixels
from sim import SceneConfig, World, apply_sensor, render
from sim.camera import RenderedFrame

SEEDS = (0, 1, 2)


@pytest.fixture(scope="module")
def scenes() -> list[tuple[RenderedFrame, dict[int, int]]]:
    out = []
    for seed in SEEDS:
        with World(SceneConfig(seed=seed, objects=8), robot=True) as world:
            out.append((render(world), {s.id: world.bodies[s.id] for s in world.specs}))
    return out


def test_a_clean_frame_keeps_its_colours(scenes) -> None:
    cfg = PerceptionConfig()
    for rendered, _ in scenes:
        frame = to_frame(rendered)
        balanced, gains = balance(frame, cfg)
        # The reference colour is the rendered table's: a change of the table or the light
        # would show here.
        assert gains is None and balanced is frame


def test_white_balance_and_exposure_are_undone_against_the_table(scenes) -> None:
    cfg = PerceptionConfig()
    for seed, (rendered, bodies) in zip(SEEDS, scenes, strict=True):
        clean = to_frame(rendered)
        for sensor in ("d435", "kinect"):
            noisy = to_frame(apply_sensor(rendered, sensor, seed))
            balanced, gains = balance(noisy, cfg)
            assert gains is not None and gains.shape == (3,)
            table = table_pixels(balanced, cfg)
            assert table is not None
            assert np.abs(np.median(balanced.rgb[table], axis=0) - cfg.table_colour).max() <= 2
            # The objects' colours come nearer what a well-balanced camera gives.
            objects = np.isin(rendered.seg, list(bodies.values())) & ~rendered.ignore
            before = np.abs(noisy.rgb[objects].astype(float) - clean.rgb[objects]).mean()
            after = np.abs(balanced.rgb[objects].astype(float) - clean.rgb[objects]).mean()
            assert after < before, (seed, sensor, before, after)
    without = replace(cfg, table_colour=None)
    noisy = to_frame(apply_sensor(scenes[0][0], "d435", 0))
    assert balance(noisy, without) == (noisy, None)


def test_a_frame_without_depth_or_table_keeps_its_colours(scenes) -> None:
    noisy = to_frame(apply_sensor(scenes[0][0], "d435", 0))
    assert balance(replace(noisy, depth=None), PerceptionConfig()) == (
        replace(noisy, depth=None),
        None,
    )
    far = replace(noisy, depth=np.zeros_like(noisy.depth))
    assert balance(far, PerceptionConfig())[1] is None


def _true_box_ious(
    scenes: list[tuple[RenderedFrame, dict[int, int]]], sensor: str, border_px: int
) -> np.ndarray:
    """Each object's (200 px or more) IoU of its true box with the nearest proposal's box."""
    cfg = replace(PerceptionConfig(), border_px=border_px)
    out = []
    for seed, (rendered, bodies) in zip(SEEDS, scenes, strict=True):
        frame = to_frame(rendered if sensor == "clean" else apply_sensor(rendered, sensor, seed))
        boxes = np.array([p.box for p in propose(balance(frame, cfg)[0], cfg)])
        for body in bodies.values():
            ys, xs = np.nonzero(rendered.seg == body)
            if len(ys) >= 200:
                truth = np.array([[xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]], float)
                out.append(box_iou(truth, boxes).max())
    return np.array(out)


def test_boxes_reach_over_the_border_the_depth_lost(scenes) -> None:
    border = PerceptionConfig().border_px
    plain, grown = _true_box_ious(scenes, "d435", 0), _true_box_ious(scenes, "d435", border)
    # On these scenes: median IoU with the object's true box 0.88 without, 0.98 with.
    assert np.median(grown) >= 0.94 and np.median(grown) > np.median(plain) + 0.04
    assert (grown > 0.5).sum() >= (plain > 0.5).sum()
    # A clean frame has little border to reach: its boxes were right and stay right.
    plain, grown = _true_box_ious(scenes, "clean", 0), _true_box_ious(scenes, "clean", border)
    assert grown.mean() >= plain.mean() and np.median(grown) >= 0.98
