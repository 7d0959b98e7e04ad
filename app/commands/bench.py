"""`refground bench [--suite ...]`: the latency and quality tables of every issue with a number."""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable

from app.errors import AppError

SUITES = ("grounding", "proposals", "robot", "scene", "dialog", "app", "speech", "mic")
# sim.SENSOR_NAMES, written out so that parsing the command line does not load the simulator.
SENSORS = ("clean", "d435", "kinect")


def whole_number(least: int) -> Callable[[str], int]:
    """An argparse type: a whole number from `least` (argparse turns the ArgumentTypeError into
    one usage line)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a whole number, got {text!r}") from None
        if value < least:
            raise argparse.ArgumentTypeError(f"must be at least {least}, got {value}")
        return value

    return parse


scene_count = whole_number(1)  # --scenes
seed_number = whole_number(0)  # --first-seed


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "bench",
        help="print latency and quality tables",
        description="grounding: load and query latency per object count (the default); "
        "proposals: recall, precision and ms per frame of the RGB-D segmentation over 20 scenes "
        "(clean, and with --sensor beside that sensor model's frames); "
        "robot: pick and place success, false successes and wall time over 40 scenes; "
        "scene: sample + settle + render time per object count; dialog: scripted pick-and-place "
        "dialogues over 20 scenes, generated questions grounded again, a 1,000-turn soak; "
        "app: Send to highlight and a pick shown to completion, timed in headless Chromium over "
        "5 scenes of 10 objects; speech: word error rate, yes/no answers and decoding time on "
        "espeak-ng speech about 6 scenes; mic: those commands through a virtual microphone "
        "(PulseAudio) at 44.1 kHz stereo and 48 kHz mono against their samples, stops right "
        "after the words and the end of the words noticed; all: every suite.",
    )
    parser.add_argument("--suite", choices=(*SUITES, "all"), default="grounding")
    parser.add_argument(
        "--sensor",
        choices=SENSORS,
        default="clean",
        help="proposals: a row for this sensor model (sim/sensor.py) beside the clean one; "
        "robot: the pick found from this sensor model's proposals (its centroid and extent)",
    )
    parser.add_argument(
        "--scenes",
        type=scene_count,
        help="scenes for proposals (20), robot (40), dialog (20), app (5), speech and mic (6)",
    )
    parser.add_argument(
        "--first-seed",
        type=seed_number,
        default=0,
        help="robot and dialog: the first scene's seed (default 0)",
    )
    parser.add_argument(
        "--beyond",
        action="store_true",
        help="dialog: issue 31's bench instead (sets, taught names, put it back, questions "
        "about the table, wordings not understood; 20 scenes); exits 1 when a floor is missed",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    suites = SUITES if args.suite == "all" else (args.suite,)
    if args.sensor != "clean" and suites not in (("proposals",), ("robot",)):
        raise AppError(
            f"--sensor {args.sensor} is measured by --suite proposals and --suite robot only so "
            "far; leave it out for the other suites."
        )
    if args.beyond and suites != ("dialog",):
        raise AppError("--beyond is a part of --suite dialog; use it with --suite dialog.")
    code = 0
    for suite in suites:
        print(f"== {suite} ==")
        if suite == "grounding":
            from app.bench.grounding import bench_latency, format_rows

            rows = bench_latency()
            print(format_rows(rows))
            by_count = {r.objects: r.query_ms for r in rows}
            if 10 in by_count and 30 in by_count:
                print(f"query time 30 vs 10 objects: {by_count[30] / by_count[10]:.2f}x")
        elif suite == "proposals":
            from app.bench import proposals as bench_proposals

            seeds = range(args.scenes or 20)
            if args.sensor == "clean":
                print(json.dumps(bench_proposals.proposal_quality(seeds=seeds), indent=1))
            else:
                table = bench_proposals.proposal_rows(seeds=seeds, sensors=("clean", args.sensor))
                print(bench_proposals.format_rows(table))
                print(json.dumps(table, indent=1))
        elif suite == "robot":
            from app.bench.robot import bench_pick_place

            bench_pick_place(
                n_scenes=args.scenes or 40, first_seed=args.first_seed, sensor=args.sensor
            )
        elif suite == "dialog":
            if args.beyond:
                from app.bench.beyond import DEFAULT_SCENES, bench_beyond

                met = bench_beyond(scenes=args.scenes or DEFAULT_SCENES, first_seed=args.first_seed)
                code = max(code, 0 if met else 1)
                continue
            from app.bench.dialog import bench_dialog

            bench_dialog(scenes=args.scenes or 20, first_seed=args.first_seed)
        elif suite == "app":
            from app.bench.app import bench_app, format_trials

            print(format_trials(bench_app(scenes=args.scenes or 5)))
        elif suite == "speech":
            from app.bench.speech import SEEDS, bench_speech, format_report

            print(format_report(bench_speech(seeds=range(args.scenes or len(SEEDS)))))
        elif suite == "mic":
            from app.bench import mic as bench_mic

            seeds = range(args.scenes or len(bench_mic.SEEDS))
            print(bench_mic.format_report(bench_mic.bench_mic(seeds=seeds)))
        else:
            from app.bench.scene import bench_scene, format_scene_rows

            print(format_scene_rows(bench_scene()))
    return code
