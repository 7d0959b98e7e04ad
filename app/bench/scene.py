"""Time to sample, settle and render a simulated scene, per object count.

python -m app.bench.scene        # prints one line per object count; floor: 15 objects <= 1 s
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

from sim import CameraConfig, SceneConfig, World, render, scene_record

SCENE_SECONDS_FLOOR = 1.0


@dataclass(frozen=True)
class SceneTiming:
    """Median milliseconds over the repeats: world (sample + build + settle), render, record."""

    objects: int
    world_ms: float
    render_ms: float
    record_ms: float

    @property
    def total_ms(self) -> float:
        return self.world_ms + self.render_ms + self.record_ms


def bench_scene(
    counts: Sequence[int] = (1, 5, 10, 15, 20, 30), repeats: int = 3
) -> list[SceneTiming]:
    """Median timings of building, rendering and recording seeded scenes of each size."""
    rows = []
    for count in counts:
        parts: list[tuple[float, float, float]] = []
        for seed in range(repeats):
            t0 = time.perf_counter()
            with World(SceneConfig(seed=seed, objects=count)) as world:
                t1 = time.perf_counter()
                frame = render(world, CameraConfig())
                t2 = time.perf_counter()
                scene_record(world, frame)
                t3 = time.perf_counter()
            parts.append((t1 - t0, t2 - t1, t3 - t2))
        world_s, render_s, record_s = (statistics.median(p[i] for p in parts) for i in range(3))
        rows.append(SceneTiming(count, 1000 * world_s, 1000 * render_s, 1000 * record_s))
    return rows


def format_scene_rows(rows: Sequence[SceneTiming]) -> str:
    """The rows as a table, one line per object count."""
    lines = [f"{'objects':>7} {'world ms':>9} {'render ms':>10} {'record ms':>10} {'total ms':>9}"]
    lines += [
        f"{r.objects:7d} {r.world_ms:9.1f} {r.render_ms:10.1f} {r.record_ms:10.1f}"
        f" {r.total_ms:9.1f}"
        for r in rows
    ]
    return "\n".join(lines)


def main() -> None:
    print(format_scene_rows(bench_scene()))


if __name__ == "__main__":
    main()
