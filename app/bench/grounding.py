"""How long grounding takes per object count: `Grounder.load` (proposals, features, captions)
once per scene, and `Grounder.query` per expression.

    python -m app.bench.grounding            # prints the table for 1, 5, 10, 20, 30 objects

Floors at 10 objects: load <= 300 ms, query <= 30 ms; from 10 to 30 objects the query time
grows at most 3x (relevancy clustering caps stage 2 at k = 10 regions, paper §III-C).
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from app.bridge.frames import render_seed
from grounding import Grounder, Models, build_models

QUERIES = (
    "the red cup",
    "the bowl left of the green bottle",
    "the second cup from the left",
    "the biggest box",
    "the can on your right",
    "the purple elephant",
)
LOAD_FLOOR_MS, QUERY_FLOOR_MS, QUERY_GROWTH = 300.0, 30.0, 3.0
# Scene seed per object count (any seed works; fixed so that runs compare).
BENCH_SEED = 7


@dataclass(frozen=True)
class LatencyRow:
    """Median milliseconds for one object count; proposals = how many regions were found."""

    objects: int
    proposals: int
    load_ms: float
    proposals_ms: float
    features_ms: float
    captions_ms: float
    query_ms: float


def bench_latency(
    counts: Sequence[int] = (1, 5, 10, 20, 30),
    repeats: int = 3,
    models: Models | None = None,
    threads: int = 1,
) -> list[LatencyRow]:
    """Median load and query times on a rendered scene per object count (segmented
    proposals, `threads` torch threads), after one warm-up load and query (WordNet and torch
    load once per process)."""
    torch.set_num_threads(threads)
    grounder = Grounder(models if models is not None else build_models())
    rows = []
    warm = False
    for count in counts:
        frame, _ = render_seed(BENCH_SEED, count)
        if not warm:
            grounder.load(frame)
            grounder.query(QUERIES[0])
            warm = True
        loads = []
        for _ in range(repeats):
            grounder.load(frame)
            loads.append(grounder.scene.load_ms)
        queries = []
        for _ in range(repeats):
            for text in QUERIES:
                start = time.perf_counter()
                grounder.query(text)
                queries.append(1000.0 * (time.perf_counter() - start))

        def median(part: str, loads: list[dict[str, float]] = loads) -> float:
            return statistics.median(ms[part] for ms in loads)

        rows.append(
            LatencyRow(
                objects=count,
                proposals=len(grounder.scene.boxes),
                load_ms=median("total"),
                proposals_ms=median("proposals"),
                features_ms=median("features"),
                captions_ms=median("captions"),
                query_ms=statistics.median(queries),
            )
        )
    return rows


def format_rows(rows: Sequence[LatencyRow]) -> str:
    """The rows as a table, one line per object count."""
    head = (
        f"{'objects':>7} {'found':>5} {'load ms':>8} {'(prop.':>7} {'feat.':>6} {'capt.)':>7}"
        f" {'query ms':>9}"
    )
    lines = [head]
    for r in rows:
        lines.append(
            f"{r.objects:7d} {r.proposals:5d} {r.load_ms:8.1f} {r.proposals_ms:7.1f}"
            f" {r.features_ms:6.1f} {r.captions_ms:7.1f} {r.query_ms:9.1f}"
        )
    return "\n".join(lines)


def main() -> None:
    print(format_rows(bench_latency()))


if __name__ == "__main__":
    main()
