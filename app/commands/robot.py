"""`refground robot --seed N [--objects K] --pick ID [--place ID] [--json]`: the simulated arm on
ground-truth ids (for testing the robot alone)."""

from __future__ import annotations

import argparse
import json

from sim import PickPlaceConfig, SceneConfig, pick_and_place


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "robot",
        help="pick (and place) scene objects by id with the simulated MICO arm",
        description="Builds scene SEED, picks object ID with a top-down or forward grasp, "
        "optionally places it on or in object --place, and reports what physically happened.",
    )
    parser.add_argument("--seed", type=int, required=True, help="scene seed (integer >= 0)")
    parser.add_argument("--objects", type=int, default=8, help="number of objects, 1-30 (8)")
    parser.add_argument("--pick", type=int, required=True, metavar="ID", help="object id to pick")
    parser.add_argument("--place", type=int, metavar="ID", help="object id to place it on")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(func=run)


def summary(result: dict, cfg: PickPlaceConfig) -> str:
    """A short human-readable account of a `pick_and_place` result."""
    pick = result["pick"]
    lines = [
        f"pick {cfg.pick}: ok ({pick['grasp']} grasp)"
        if pick["ok"]
        else f"pick {cfg.pick}: failed: {pick['reason']}"
    ]
    place = result["place"]
    if place is not None:
        lines.append(
            f"place on {cfg.place}: ok"
            if place["ok"]
            else f"place on {cfg.place}: failed: {place['reason']}"
        )
    moved = {o["id"]: o["position"] for o in result["final"]}
    lines.append(f"object {cfg.pick} is now at " + ", ".join(f"{v:.3f}" for v in moved[cfg.pick]))
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    cfg = PickPlaceConfig(
        scene=SceneConfig(seed=args.seed, objects=args.objects), pick=args.pick, place=args.place
    )
    result = pick_and_place(cfg)
    print(json.dumps(result) if args.json else summary(result, cfg))
    return 0
