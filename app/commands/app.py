"""`refground app`: the browser app (viser) over the dialogue manager and the simulated arm."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.errors import AppError
from app.ui.config import ASR_CHOICES, AppConfig
from app.web.config import check_port_free


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "app",
        help="speak or type to the robot in the browser",
        description="Serve the app: the camera's point cloud and the arm in the browser; type or "
        "say what to pick up or where to put it, see the robot's guess highlighted and its "
        "question, answer Yes or No, watch it act. Open the printed address in a browser.",
    )
    parser.add_argument("--seed", type=int, default=0, help="scene seed (default 0)")
    parser.add_argument("--objects", type=int, default=8, help="objects in the scene, 1-30 (8)")
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (127.0.0.1)")
    parser.add_argument("--port", type=int, default=8080, help="port to listen on (8080)")
    parser.add_argument(
        "--asr",
        choices=ASR_CHOICES,
        default="auto",
        help="speech engine for Speak and Upload audio (auto: vosk when a model is found, "
        "else pocketsphinx; none: typing only)",
    )
    parser.add_argument(
        "--mic",
        metavar="DEVICE",
        help="the input device for Speak: an index or words of its name, as `refground "
        "transcribe --list-mics` prints them (default: the default input)",
    )
    parser.add_argument(
        "--log", metavar="FILE", help="append the dialogue as JSON lines (turns and user inputs)"
    )
    parser.add_argument("--quiet", action="store_true", help="do not speak the robot's lines")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.log is not None and Path(args.log).is_dir():
        raise AppError(f"--log {args.log} is a folder; give a file name.")
    cfg = AppConfig(
        seed=args.seed,
        objects=args.objects,
        host=args.host,
        port=args.port,
        asr=args.asr,
        mic=args.mic,
        log=Path(args.log) if args.log else None,
        speak=not args.quiet,
    )
    if cfg.mic is not None:  # a device named that is not there: said before anything loads
        from dialog.speech import find_input

        find_input(cfg.mic)
    check_port_free(cfg.host, cfg.port)
    # The app's modules (torch, viser, the simulator) load once the settings were found good.
    from app.ui.app import serve

    serve(cfg)
    return 0
