"""Object proposals: unit behaviour on synthetic frames, and quality floors on simulated scenes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.perception import PerceptionConfig, Proposal, proposals_from_boxes, propose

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
    from app.bench_proposals import proposal_quality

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
