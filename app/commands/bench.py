"""`refground bench [--suite ...]`: the latency and quality tables of every issue with a number."""

from __future__ import annotations

import argparse
import json

SUITES = ("grounding", "proposals", "robot", "scene")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="print latency and quality tables",
        description="grounding: load and query latency per object count (the default); "
        "proposals: recall, precision and ms per frame of the RGB-D segmentation over 20 scenes; "
        "robot: pick and place success and wall time over 20 scenes; "
        "scene: sample + settle + render time per object count; all: every suite.",
    )
    parser.add_argument("--suite", choices=(*SUITES, "all"), default="grounding")
    parser.add_argument("--scenes", type=int, default=20, help="scenes for proposals/robot (20)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    suites = SUITES if args.suite == "all" else (args.suite,)
    for suite in suites:
        print(f"== {suite} ==")
        if suite == "grounding":
            from app.bench_grounding import bench_latency, format_rows

            rows = bench_latency()
            print(format_rows(rows))
            by_count = {r.objects: r.query_ms for r in rows}
            if 10 in by_count and 30 in by_count:
                print(f"query time 30 vs 10 objects: {by_count[30] / by_count[10]:.2f}x")
        elif suite == "proposals":
            from app.bench_proposals import proposal_quality

            print(json.dumps(proposal_quality(seeds=range(args.scenes)), indent=1))
        elif suite == "robot":
            from app.bench_robot import bench_pick_place

            bench_pick_place(n_scenes=args.scenes)
        else:
            from app.bench_scene import bench_scene, format_scene_rows

            print(format_scene_rows(bench_scene()))
    return 0
