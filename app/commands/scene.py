"""`refground scene --seed N [--objects K] --out DIR [--width W --height H] [--sensor NAME]`: one
rendered scene, as a clean render or as a real RGB-D sensor would give it."""

from __future__ import annotations

import argparse

from sim import SENSOR_NAMES, CameraConfig, SceneConfig, save_scene


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "scene",
        help="render one simulated tabletop scene to a folder",
        description="Renders scene SEED from the RGB-D camera and writes rgb.png, depth.png "
        "(16-bit mm), camera.json, ignore.png and scene.json into DIR.",
    )
    parser.add_argument("--seed", type=int, required=True, help="scene seed (integer >= 0)")
    parser.add_argument("--objects", type=int, default=8, help="number of objects, 1-30 (8)")
    parser.add_argument("--out", required=True, metavar="DIR", help="folder to write")
    parser.add_argument("--width", type=int, default=640, help="image width in pixels (640)")
    parser.add_argument("--height", type=int, default=480, help="image height in pixels (480)")
    parser.add_argument(
        "--sensor",
        choices=SENSOR_NAMES,
        default="clean",
        help="colour and depth as this sensor gives them: depth noise growing with distance "
        "squared, no reading at borders and in holes, quantisation, white balance and exposure "
        "drift, colour noise and JPEG (sim/sensor.py); the ground truth is the same (clean)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cfg = SceneConfig(seed=args.seed, objects=args.objects)
    cam = CameraConfig(width=args.width, height=args.height)
    save_scene(args.out, cfg, cam, sensor=args.sensor)
    return 0
