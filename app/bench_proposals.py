"""How well `grounding.perception.propose` finds the objects of simulated scenes, and how fast:

python -m app.bench_proposals    # 20 scenes of 6 to 14 objects, prints JSON
"""

from __future__ import annotations

import json
import time
from collections.abc import Iterable

import numpy as np
from scipy.optimize import linear_sum_assignment

from grounding.boxes import box_iou
from grounding.frame import Frame
from grounding.perception import PerceptionConfig, propose
from sim.camera import CameraConfig, RenderedFrame, render, scene_record
from sim.scene import SceneConfig
from sim.world import World

# An object counts for recall when at least half of it is in view; a proposal and an object
# match when their boxes overlap with IoU > 0.5 (the RefCOCO criterion, reference/grounding.md).
MIN_VISIBLE = 0.5
MIN_IOU = 0.5


def truth_boxes(
    rendered: RenderedFrame, visible: dict[int, float]
) -> tuple[np.ndarray, np.ndarray]:
    """Boxes (K, 4) of every object the segmentation shows (however little, so that a proposal
    of a mostly hidden object is no false one), and whether each counts for recall (K,) bool."""
    seg = rendered.seg
    boxes, counted = [], []
    for oid in (int(v) for v in np.unique(seg) if v > 0):
        ys, xs = np.nonzero(seg == oid)
        boxes.append([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1])
        counted.append(visible.get(oid, 0.0) >= MIN_VISIBLE)
    return np.array(boxes, float).reshape(-1, 4), np.array(counted, bool)


def as_frame(rendered: RenderedFrame) -> Frame:
    """The frame grounding sees, depth rounded to millimetres as depth.png stores it."""
    depth = (np.round(rendered.depth * 1000.0) / 1000.0).astype(np.float32)
    return Frame(rendered.rgb, depth, rendered.K, rendered.T_world_from_camera, rendered.ignore)


def proposal_quality(
    seeds: Iterable[int] = range(20),
    objects: tuple[int, int] = (6, 14),
    cfg: PerceptionConfig | None = None,
) -> dict:
    """Recall (objects >= 50 % visible found) and precision (proposals that are an object), both
    one-to-one at box IoU > 0.5, and wall-clock and CPU milliseconds per `propose` call, over
    scenes of `objects[0] + seed % (objects[1] - objects[0] + 1)` objects."""
    lo, hi = objects
    found = counted_total = true_proposals = n_proposals = 0
    wall, cpu = [], []
    for seed in seeds:
        with World(SceneConfig(seed=seed, objects=lo + seed % (hi - lo + 1))) as world:
            rendered = render(world, CameraConfig())
            record = scene_record(world, rendered)
        frame = as_frame(rendered)
        start, start_cpu = time.perf_counter(), time.process_time()
        proposals = propose(frame, cfg)
        wall.append((time.perf_counter() - start) * 1000.0)
        cpu.append((time.process_time() - start_cpu) * 1000.0)
        visible = {o["id"]: o["visible_fraction"] for o in record["objects"]}
        truth, counted = truth_boxes(rendered, visible)
        iou = box_iou(np.array([p.box for p in proposals], float).reshape(-1, 4), truth)
        rows, cols = linear_sum_assignment(-iou)
        hit = iou[rows, cols] > MIN_IOU
        found += int(counted[cols[hit]].sum())
        counted_total += int(counted.sum())
        true_proposals += int(hit.sum())
        n_proposals += len(proposals)
    return {
        "scenes": len(wall),
        "objects_counted": counted_total,
        "proposals": n_proposals,
        "recall": found / max(counted_total, 1),
        "precision": true_proposals / max(n_proposals, 1),
        "ms_mean": float(np.mean(wall)) if wall else 0.0,
        "ms_max": float(np.max(wall)) if wall else 0.0,
        "cpu_ms_mean": float(np.mean(cpu)) if cpu else 0.0,
    }


def main() -> None:
    print(json.dumps(proposal_quality(), indent=1))


if __name__ == "__main__":
    main()
