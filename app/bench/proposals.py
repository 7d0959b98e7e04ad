"""How well `grounding.perception.propose` finds the objects of simulated scenes, and how fast,
on clean renders and as a sensor model (sim/sensor.py) gives them:

python -m app.bench.proposals           # 20 scenes of 6 to 14 objects, prints JSON
python -m app.bench.proposals d435      # clean and d435 rows side by side
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Iterable, Sequence

import numpy as np
from scipy.optimize import linear_sum_assignment

from grounding import Frame, PerceptionConfig, box_iou, propose_with_stats
from grounding.perception import balance
from sim.camera import CameraConfig, RenderedFrame, render, scene_record
from sim.scene import SceneConfig
from sim.sensor import apply_sensor, check_sensor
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


class _Tally:
    """Counts and times of one sensor's row."""

    def __init__(self) -> None:
        self.found = self.counted = self.true = self.proposals = self.capped = 0
        self.wall: list[float] = []
        self.cpu: list[float] = []

    def add(
        self,
        rendered: RenderedFrame,
        frame: Frame,
        visible: dict[int, float],
        cfg: PerceptionConfig | None,
    ) -> None:
        start, start_cpu = time.perf_counter(), time.process_time()
        # As Grounder.load finds them: the colours balanced against the table first.
        proposals, stats = propose_with_stats(balance(frame, cfg or PerceptionConfig())[0], cfg)
        self.wall.append((time.perf_counter() - start) * 1000.0)
        self.cpu.append((time.process_time() - start_cpu) * 1000.0)
        self.capped += stats.capped is not None
        truth, counted = truth_boxes(rendered, visible)
        iou = box_iou(np.array([p.box for p in proposals], float).reshape(-1, 4), truth)
        rows, cols = linear_sum_assignment(-iou)
        hit = iou[rows, cols] > MIN_IOU
        self.found += int(counted[cols[hit]].sum())
        self.counted += int(counted.sum())
        self.true += int(hit.sum())
        self.proposals += len(proposals)

    def row(self, sensor: str) -> dict:
        wall, cpu = self.wall, self.cpu
        return {
            "sensor": sensor,
            "scenes": len(wall),
            "objects_counted": self.counted,
            "proposals": self.proposals,
            "recall": self.found / max(self.counted, 1),
            "precision": self.true / max(self.proposals, 1),
            "ms_mean": float(np.mean(wall)) if wall else 0.0,
            "ms_max": float(np.max(wall)) if wall else 0.0,
            "cpu_ms_mean": float(np.mean(cpu)) if cpu else 0.0,
            "cpu_ms_max": float(np.max(cpu)) if cpu else 0.0,
            "capped": self.capped,
        }


def proposal_rows(
    seeds: Iterable[int] = range(20),
    objects: tuple[int, int] = (6, 14),
    cfg: PerceptionConfig | None = None,
    sensors: Sequence[str] = ("clean",),
) -> list[dict]:
    """One row per sensor over the same scenes (each rendered once, then given as each sensor
    gives it, noise seeded by the scene's seed): recall (objects >= 50 % visible found) and
    precision (proposals that are an object), both one-to-one at box IoU > 0.5, wall-clock and
    CPU milliseconds per `propose` call, and how many frames reached a cap on the work, over
    scenes of `objects[0] + seed % (objects[1] - objects[0] + 1)` objects."""
    lo, hi = objects
    tallies = {check_sensor(name): _Tally() for name in sensors}
    for seed in seeds:
        with World(SceneConfig(seed=seed, objects=lo + seed % (hi - lo + 1))) as world:
            rendered = render(world, CameraConfig())
            record = scene_record(world, rendered)
        visible = {o["id"]: o["visible_fraction"] for o in record["objects"]}
        for name, tally in tallies.items():
            tally.add(rendered, as_frame(apply_sensor(rendered, name, seed)), visible, cfg)
    return [tally.row(name) for name, tally in tallies.items()]


def proposal_quality(
    seeds: Iterable[int] = range(20),
    objects: tuple[int, int] = (6, 14),
    cfg: PerceptionConfig | None = None,
    sensor: str = "clean",
) -> dict:
    """`proposal_rows` for one sensor."""
    return proposal_rows(seeds, objects, cfg, (sensor,))[0]


def format_rows(rows: list[dict]) -> str:
    """The rows side by side: recall, precision, ms per frame (mean, max), CPU ms, capped."""
    lines = [
        "| sensor | recall | precision | ms mean | ms max | CPU ms | capped |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['sensor']} | {r['recall']:.3f} | {r['precision']:.3f} | {r['ms_mean']:.0f} | "
            f"{r['ms_max']:.0f} | {r['cpu_ms_mean']:.0f} | {r['capped']} |"
        )
    return "\n".join(lines)


def main() -> None:
    sensors = sys.argv[1:]
    if sensors:
        rows = proposal_rows(sensors=("clean", *sensors))
        print(format_rows(rows))
        print(json.dumps(rows, indent=1))
    else:
        print(json.dumps(proposal_quality(), indent=1))


if __name__ == "__main__":
    main()
