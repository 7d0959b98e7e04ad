"""`refground dialog --seed N [--objects K] [--script FILE] --jsonl`: the dialogue manager with the
simulated robot, without audio.

    printf 'pick up the red cup\\nyes\\nput it in the bowl\\nyes\\n' > turns.txt
    refground dialog --seed 3 --script turns.txt --jsonl

User turns come one per line from --script FILE or stdin (an empty line is a turn too). After the
opening line and after each turn it writes the robot's turn: with --jsonl one JSON line as in
CONTRACT.md, else "robot: ..." lines. At end of input, {"final": [{"id", "position"}]}.
"""

from __future__ import annotations

import argparse
import io
import json
import sys
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TextIO

from app.bridge import TORCH_THREADS
from app.errors import AppError
from grounding import clean_text

if TYPE_CHECKING:
    from dialog import Turn


@dataclass(frozen=True)
class DialogRunConfig:
    """One scripted dialogue: the scene, where the user's lines come from (None: stdin) and
    whether turns are written as JSON lines."""

    seed: int = 0
    objects: int = 8
    script: Path | None = None
    jsonl: bool = False


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "dialog",
        help="talk to the simulated robot in text (pick up ..., yes, no, put it in ...)",
        description="Builds scene SEED and runs the dialogue manager on the user's lines from "
        "--script FILE or stdin, one turn per line; each robot turn is printed (--jsonl: one "
        "JSON line each, CONTRACT.md), and at the end the objects' final positions.",
    )
    parser.add_argument("--seed", type=int, required=True, help="scene seed (integer >= 0)")
    parser.add_argument("--objects", type=int, default=8, help="number of objects, 1-30 (8)")
    parser.add_argument("--script", type=Path, help="file of user turns, one per line (stdin)")
    parser.add_argument("--jsonl", action="store_true", help="write each turn as a JSON line")
    parser.set_defaults(func=run)


def _lines(stream: TextIO) -> Iterable[str]:
    for line in stream:
        yield line.rstrip("\r\n")


def _write(turn: Turn, out: TextIO, jsonl: bool) -> None:
    if jsonl:
        out.write(json.dumps(turn.to_json()) + "\n")
    else:
        extra = (
            f" [{turn.action.type} {'ok' if turn.action.ok else 'failed'}]" if turn.action else ""
        )
        out.write(f"robot: {turn.say}{extra}\n")
    out.flush()


def run_dialog(cfg: DialogRunConfig, lines: Iterable[str], out: TextIO) -> list[dict]:
    """Runs the dialogue over `lines`, writing each turn to `out`; the final object positions.
    The scene is checked before torch and the simulator load (in seconds)."""
    from sim.scene import SceneConfig

    scene = SceneConfig(seed=cfg.seed, objects=cfg.objects)
    import torch

    from app.bridge.dialog_session import session
    from grounding import Grounder

    torch.set_num_threads(TORCH_THREADS)
    grounder = Grounder()
    with session(scene.seed, scene.objects, grounder) as s:
        _write(s.manager.start(), out, cfg.jsonl)
        for line in lines:
            if not cfg.jsonl:  # as the manager reads it: never raw escape sequences
                out.write(f"you: {clean_text(line)}\n")
            _write(s.manager.handle(line), out, cfg.jsonl)
        return s.robot.final()


def run(args: argparse.Namespace) -> int:
    cfg = DialogRunConfig(args.seed, args.objects, args.script, args.jsonl)
    if cfg.script is None:
        # Typed input may hold any bytes: undecodable ones become U+FFFD, a turn like any other.
        if isinstance(sys.stdin, io.TextIOWrapper):
            sys.stdin.reconfigure(errors="replace")
        lines: Iterable[str] = _lines(sys.stdin)
    else:
        if not cfg.script.is_file():
            raise AppError(f"--script {cfg.script} is not a readable file.")
        try:  # read whole before the scene is built, so a bad file writes nothing
            lines = cfg.script.read_text(encoding="utf-8").splitlines()
        except UnicodeDecodeError as exc:
            raise AppError(f"--script {cfg.script} is not UTF-8 text ({exc.reason}).") from exc
    final = run_dialog(cfg, lines, sys.stdout)
    sys.stdout.write(json.dumps({"final": final}) + "\n")
    return 0
