"""Object proposals: unit behaviour on synthetic frames, and quality floors on simulated scenes."""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np
import pytest

from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.perception import (
    PerceptionConfig,
    Proposal,
    ProposalStats,
    proposals_from_boxes,
    propose,
    propose_with_stats,
    segment,
)

RED, BLUE, GREEN, GREY = (200, 30, 30), (30, 40, 200), (40, 170, 50), (60, 60, 60)


def _box_of(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1], float)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    w = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    h = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = w * h
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _matches(proposals: list[Proposal], masks: list[np.ndarray]) -> list[float]:
    """Best box IoU of each true mask over the proposals."""
    return [max((_iou(np.array(p.box), _box_of(m)) for p in proposals), default=0.0) for m in masks]


def test_touching_boxes_of_different_colours_come_apart(synthetic):
    Block = synthetic.Block
    frame, masks = synthetic.render(
        [Block(0.35, -0.03, (0.06, 0.06, 0.08), RED), Block(0.35, 0.03, (0.06, 0.06, 0.08), BLUE)]
    )
    proposals = propose(frame)
    assert len(proposals) == 2
    assert min(_matches(proposals, masks)) > 0.85


def test_same_colour_box_behind_another_is_its_own_proposal(synthetic):
    Block = synthetic.Block
    frame, masks = synthetic.render(
        [Block(0.45, 0.0, (0.06, 0.06, 0.08), RED), Block(0.30, 0.02, (0.06, 0.06, 0.16), RED)]
    )
    proposals = propose(frame)
    assert len(proposals) == 2
    assert min(_matches(proposals, masks)) > 0.7


def test_an_object_cut_in_two_by_a_nearer_one_stays_one_proposal(synthetic):
    Block = synthetic.Block
    long_box = Block(0.33, 0.0, (0.05, 0.22, 0.04), RED)
    frame, masks = synthetic.render([long_box, Block(0.42, 0.0, (0.05, 0.06, 0.12), BLUE)])
    ys, xs = np.nonzero(masks[0])
    assert not masks[0][:, (xs.min() + xs.max()) // 2].any()
    proposals = propose(frame)
    assert len(proposals) == 2
    assert min(_matches(proposals, masks)) > 0.85


def test_ignore_mask_removes_the_robots_pixels(synthetic):
    Block = synthetic.Block
    robot = Block(0.15, 0.0, (0.08, 0.08, 0.10), GREY)
    frame, masks = synthetic.render([Block(0.40, 0.10, (0.05, 0.05, 0.06), GREEN)], robot=robot)
    assert frame.ignore is not None and frame.ignore.any()
    proposals = propose(frame)
    assert len(proposals) == 1
    assert not any((p.mask & frame.ignore).any() for p in proposals)
    unfiltered = Frame(frame.rgb, frame.depth, frame.K, frame.T_world_from_camera, None)
    assert len(propose(unfiltered)) == 2


def test_things_in_the_air_or_too_tall_are_not_objects(synthetic):
    Block = synthetic.Block
    frame, _ = synthetic.render(
        [
            Block(0.40, -0.10, (0.05, 0.05, 0.05), RED, z0=0.15),
            Block(0.20, 0.15, (0.10, 0.10, 0.60), BLUE),
            Block(0.45, 0.10, (0.05, 0.05, 0.06), GREEN),
        ]
    )
    proposals = propose(frame)
    assert len(proposals) == 1
    assert proposals[0].centroid is not None and proposals[0].centroid[1] == pytest.approx(
        0.10, abs=0.02
    )


def test_a_lowest_reading_a_little_up_rests_when_a_sensor_lost_the_border_below_it(synthetic):
    # A block 4 cm above the table: in the air where the table just below its lower edge is
    # read; resting (a ball's silhouette lost by a sensor shows its lowest reading that high)
    # where the three rows below the edge have no reading.
    Block = synthetic.Block
    frame, masks = synthetic.render([Block(0.40, 0.0, (0.06, 0.06, 0.06), RED, z0=0.04)])
    assert frame.depth is not None
    assert propose(frame) == []
    ys, xs = np.nonzero(masks[0])
    depth = frame.depth.copy()
    for x in np.unique(xs):
        low = ys[xs == x].max()
        depth[low + 1 : low + 4, x] = 0.0
    (p,) = propose(Frame(frame.rgb, depth, frame.K, frame.T_world_from_camera, None))
    assert _iou(np.array(p.box), _box_of(masks[0])) > 0.85


def _each_found(synthetic, blocks: list) -> list[Proposal]:
    """The proposals of the blocks' frame: one for each block, its box matching the block's."""
    frame, masks = synthetic.render(blocks)
    proposals = propose(frame)
    assert len(proposals) == len(blocks)
    assert min(_matches(proposals, masks)) > 0.8
    return proposals


def test_a_block_on_a_box_of_its_colour_is_two_proposals(synthetic):
    # Colour and depth run on from the box's top to the block standing on it: one part, cut
    # above the box's level top (grounding/perception/stacks.py).
    Block = synthetic.Block
    proposals = _each_found(
        synthetic,
        [
            Block(0.38, 0.0, (0.14, 0.14, 0.06), RED),
            Block(0.38, 0.0, (0.06, 0.06, 0.08), RED, z0=0.06),
        ],
    )
    box, block = sorted(proposals, key=lambda p: p.base or 0.0)
    assert block.base == pytest.approx(0.06, abs=0.01) and box.base == pytest.approx(0.0, abs=0.01)


def test_a_box_or_a_tray_of_one_colour_alone_is_not_cut(synthetic):
    # A level top with nothing standing on it, and a tray whose walls rise around its floor.
    Block = synthetic.Block
    tray = [
        Block(0.38, 0.0, (0.16, 0.16, 0.01), RED),
        *(Block(0.38, y, (0.16, 0.01, 0.05), RED, z0=0.01) for y in (-0.075, 0.075)),
        *(Block(x, 0.0, (0.01, 0.14, 0.05), RED, z0=0.01) for x in (0.305, 0.455)),
    ]
    for blocks in ([Block(0.38, 0.0, (0.14, 0.10, 0.07), RED)], tray):
        frame, _ = synthetic.render(blocks)
        assert len(propose(frame)) == 1


def test_a_plate_on_a_narrower_can_rests_on_what_is_under_its_middle(synthetic):
    # Wider than what carries it: beside the carrier the table is seen far below its edge, and
    # under its middle the carrier's face, lower by the overhang (segment._below).
    Block = synthetic.Block
    _each_found(
        synthetic,
        [
            Block(0.38, 0.0, (0.06, 0.06, 0.12), BLUE),
            Block(0.38, 0.0, (0.16, 0.16, 0.015), RED, z0=0.12),
        ],
    )


def test_centroid_and_oriented_extent_are_in_world_metres(synthetic):
    Block = synthetic.Block
    frame, _ = synthetic.render([Block(0.40, 0.08, (0.12, 0.06, 0.05), RED, yaw=0.3)])
    (p,) = propose(frame)
    assert p.centroid is not None and p.extent is not None and p.yaw is not None
    assert p.centroid[0] == pytest.approx(0.40, abs=0.02)
    assert p.centroid[1] == pytest.approx(0.08, abs=0.02)
    assert 0.0 < p.centroid[2] < 0.05
    dx, dy, dz = p.extent
    assert dx == pytest.approx(0.12, abs=0.01)
    assert dy == pytest.approx(0.06, abs=0.015)
    assert dz == pytest.approx(0.05, abs=0.005)
    assert math.cos(2 * (p.yaw - 0.3)) > math.cos(2 * math.radians(5))
    assert p.mask.shape == frame.depth.shape and p.mask.dtype == bool


def test_gt_boxes_are_kept_exactly_and_in_order(synthetic):
    Block = synthetic.Block
    frame, masks = synthetic.render(
        [Block(0.35, -0.08, (0.05, 0.05, 0.07), RED), Block(0.45, 0.10, (0.06, 0.06, 0.05), BLUE)]
    )
    boxes = [[*_box_of(m)[:2] - 0.25, *_box_of(m)[2:] + 0.5] for m in masks[::-1]]
    proposals = proposals_from_boxes(frame, boxes)
    assert [list(p.box) for p in proposals] == boxes
    for p, m in zip(proposals, masks[::-1], strict=True):
        assert p.mask.any() and not (p.mask & ~m).any()
    assert proposals[0].centroid is not None and proposals[0].centroid[1] > 0.05
    assert proposals[1].centroid is not None and proposals[1].centroid[1] < -0.05


def test_a_gt_box_over_bare_table_has_no_centroid(synthetic):
    Block = synthetic.Block
    frame, _ = synthetic.render([Block(0.35, -0.08, (0.05, 0.05, 0.07), RED)])
    (p,) = proposals_from_boxes(frame, [[2.0, 200.0, 30.0, 230.0]])
    assert p.box == (2.0, 200.0, 30.0, 230.0)
    assert not p.mask.any() and p.centroid is None and p.extent is None


def test_bad_boxes_raise_grounding_error(synthetic):
    frame, _ = synthetic.render([])
    with pytest.raises(GroundingError, match="x2 > x1"):
        proposals_from_boxes(frame, [[10.0, 10.0, 5.0, 20.0]])
    with pytest.raises(GroundingError, match="x2 > x1"):
        proposals_from_boxes(frame, [[10.0, 10.0, np.nan, 20.0]])


def test_depth_of_another_size_raises_grounding_error(synthetic):
    frame, _ = synthetic.render([])
    with pytest.raises(GroundingError, match="same size"):
        Frame(frame.rgb, frame.depth[:-1], frame.K, frame.T_world_from_camera)
    frame.depth = frame.depth[:, :-2]
    with pytest.raises(GroundingError, match="does not match"):
        propose(frame)


def test_a_frame_without_depth_raises_grounding_error(synthetic):
    frame, _ = synthetic.render([])
    frame.depth = np.zeros_like(frame.depth)
    with pytest.raises(GroundingError, match="no depth readings.*--proposals gt"):
        propose(frame)
    frame.depth = None
    with pytest.raises(GroundingError, match="no depth readings.*--proposals gt"):
        propose(frame)


def test_config_rejects_impossible_thresholds():
    with pytest.raises(GroundingError, match="height range"):
        PerceptionConfig(min_height=0.5, max_height=0.4)
    with pytest.raises(GroundingError, match="depth range"):
        PerceptionConfig(min_depth=0.0)


@pytest.mark.slow
def test_proposals_find_the_objects_of_20_simulated_scenes_quickly():
    from app.bench.proposals import proposal_quality

    quality = proposal_quality(seeds=range(20), objects=(6, 14))
    print(
        f"\nproposals over {quality['scenes']} scenes: recall {quality['recall']:.3f}, "
        f"precision {quality['precision']:.3f}, {quality['ms_mean']:.0f} ms mean "
        f"({quality['ms_max']:.0f} max, {quality['cpu_ms_mean']:.0f} CPU) per frame"
    )
    assert quality["objects_counted"] >= 120
    assert quality["recall"] >= 0.95
    assert quality["precision"] >= 0.90
    # CPU time per frame: unlike wall-clock time it does not grow when other jobs share the cores.
    assert quality["cpu_ms_mean"] <= 150


def _table_frame(synthetic) -> tuple[Frame, np.ndarray]:
    """A 640x480 frame of the bare grey table from the synthetic frames' camera pose at full
    size (525 px focal length), and its exact depth (H, W) float32 metres."""
    w, h, focal = 640, 480, 525.0
    K = np.array([[focal, 0, w / 2], [0, focal, h / 2], [0, 0, 1.0]])
    T = synthetic.render([])[0].T_world_from_camera
    u, v = np.meshgrid(np.arange(w), np.arange(h))
    rays = np.stack([(u - w / 2) / focal, (v - h / 2) / focal, np.ones((h, w))], axis=-1)
    down = (rays @ T[:3, :3].T)[..., 2]
    depth = np.where(down < 0, -T[2, 3] / np.where(down < 0, down, -1.0), 0.0).astype(np.float32)
    return Frame(np.full((h, w, 3), 150, np.uint8), depth, K, T, None), depth


def _timed(frame: Frame) -> tuple[list[Proposal], ProposalStats, float, float]:
    """propose_with_stats on the frame, and its wall-clock and CPU milliseconds."""
    start, start_cpu = time.perf_counter(), time.process_time()
    proposals, stats = propose_with_stats(frame)
    return (
        proposals,
        stats,
        (time.perf_counter() - start) * 1e3,
        (time.process_time() - start_cpu) * 1e3,
    )


# The bound of issue 32 is 300 ms a 640x480 frame. These frames take 20 to 180 ms alone on the
# 2-core development machine; CPU time is held to the bound (it does not count other jobs'
# time), wall-clock time to twice it, the margin for a machine that others share.
BOUND_MS = 300.0


def test_salt_and_pepper_depth_of_100k_components_finishes_within_the_bound(synthetic):
    frame, table = _table_frame(synthetic)
    rng = np.random.default_rng(0)
    draw = rng.random(table.shape)
    # 30 % no reading, 30 % the table, 40 % a random depth 0.3 to 0.9 m in front of it: nearly
    # every such pixel a component of its own, speckle that goes by size before merging.
    near = rng.uniform(0.3, 0.9, table.shape).astype(np.float32)
    depth = np.where(draw < 0.3, 0.0, np.where(draw < 0.6, table, near)).astype(np.float32)
    frame = Frame(frame.rgb, depth, frame.K, frame.T_world_from_camera, None)
    cfg = PerceptionConfig()
    every = replace(cfg, min_fragment=1, max_parts=10**6)
    assert len(segment.components(segment.above_table(frame, cfg), every)[0]) > 100_000
    propose(frame)  # the first call loads open3d's and scipy's code
    proposals, stats, wall, cpu = _timed(frame)
    print(f"\nsalt and pepper: {wall:.0f} ms ({cpu:.0f} CPU), {stats.parts} parts kept")
    assert stats.parts < 300 and stats.capped is None
    assert proposals == []
    assert cpu <= BOUND_MS and wall <= 2 * BOUND_MS, (wall, cpu, stats.ms)


def test_a_frame_of_ten_thousand_parts_is_capped_and_says_so(synthetic, caplog):
    frame, table = _table_frame(synthetic)
    rng = np.random.default_rng(1)
    # 4x4-pixel tiles, each at its own depth in front of the table: about 12,000 parts of at
    # least min_fragment pixels, where sensor-model frames have under 50.
    tiles = rng.uniform(0.6, 1.0, (120, 160)).repeat(4, axis=0).repeat(4, axis=1)
    depth = np.minimum(table, tiles).astype(np.float32)
    frame = Frame(frame.rgb, depth, frame.K, frame.T_world_from_camera, None)
    propose(frame)
    with caplog.at_level("WARNING", logger="grounding.perception.proposals"):
        _, stats, wall, cpu = _timed(frame)
    print(f"\ntiles: {wall:.0f} ms ({cpu:.0f} CPU), capped: {stats.capped}")
    assert stats.capped is not None and "max_parts" in stats.capped
    assert stats.parts == PerceptionConfig().max_parts
    assert any("proposals capped" in r.getMessage() for r in caplog.records)
    assert set(stats.ms) == {"table", "components", "merge", "objects", "total"}
    assert cpu <= BOUND_MS and wall <= 2 * BOUND_MS, (wall, cpu, stats.ms)


def test_clean_frames_reach_no_cap(synthetic):
    Block = synthetic.Block
    frame, _ = synthetic.render(
        [Block(0.35, -0.03, (0.06, 0.06, 0.08), RED), Block(0.35, 0.06, (0.06, 0.06, 0.08), RED)]
    )
    _, stats = propose_with_stats(frame)
    assert stats.capped is None and stats.tests < PerceptionConfig().max_pair_tests


def test_an_object_without_readings_is_no_proposal_and_holes_are_in_no_mask(synthetic):
    Block = synthetic.Block
    frame, masks = synthetic.render(
        [Block(0.35, -0.08, (0.06, 0.06, 0.08), RED), Block(0.35, 0.08, (0.06, 0.06, 0.08), BLUE)]
    )
    assert frame.depth is not None
    depth = frame.depth.copy()
    depth[masks[0]] = 0.0  # the red box: all hole
    holes = np.random.default_rng(2).random(depth.shape) < 0.05
    depth[holes] = 0.0
    (p,) = propose(Frame(frame.rgb, depth, frame.K, frame.T_world_from_camera, None))
    assert _iou(np.array(p.box), _box_of(masks[1])) > 0.85
    assert not (p.mask & (depth == 0)).any()
    assert p.centroid is not None and p.centroid[1] == pytest.approx(0.08, abs=0.02)


def test_the_same_noisy_frame_gives_the_same_proposals(synthetic):
    Block = synthetic.Block
    frame, _ = synthetic.render([Block(0.40, 0.0, (0.06, 0.06, 0.08), GREEN)])
    assert frame.depth is not None
    rng = np.random.default_rng(3)
    noisy = (frame.depth * (1 + 0.004 * rng.standard_normal(frame.depth.shape))).astype(np.float32)
    noisy_frame = Frame(frame.rgb, noisy, frame.K, frame.T_world_from_camera, None)
    first, second = propose(noisy_frame), propose(noisy_frame)
    assert [p.box for p in first] == [p.box for p in second]
    assert [p.centroid for p in first] == [p.centroid for p in second]


@pytest.mark.slow
@pytest.mark.parametrize("sensor", ["d435", "kinect"])
def test_proposals_hold_on_sensor_model_frames_within_the_bound(sensor):
    from app.bench.proposals import proposal_rows

    clean, noisy = proposal_rows(seeds=range(20), objects=(6, 14), sensors=("clean", sensor))
    print(
        f"\n{sensor}: recall {noisy['recall']:.3f}, precision {noisy['precision']:.3f}, "
        f"{noisy['ms_mean']:.0f} ms mean ({noisy['ms_max']:.0f} max, "
        f"{noisy['cpu_ms_max']:.0f} CPU max); clean {clean['recall']:.3f} / "
        f"{clean['precision']:.3f}"
    )
    assert (clean["recall"], clean["precision"]) == (1.0, 1.0)
    assert noisy["recall"] >= 0.95 and noisy["precision"] >= 0.90
    assert noisy["capped"] == 0
    # Every frame within the bound in CPU time (wall-clock: twice it, the margin of a shared
    # 2-core machine).
    assert noisy["cpu_ms_max"] <= BOUND_MS and noisy["ms_max"] <= 2 * BOUND_MS
