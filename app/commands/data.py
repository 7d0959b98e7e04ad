"""`refground data generate --scenes N --out DIR [--workers W] [--seed S]`: a generated data set."""

from __future__ import annotations

import argparse
import signal
from pathlib import Path
from types import FrameType

from sim.dataset import DatasetConfig, generate_dataset
from sim.errors import SimError


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "data",
        help="make data sets for training and evaluation",
        description="Data-set tools.",
    )
    actions = parser.add_subparsers(dest="action", required=True, parser_class=type(parser))
    generate = actions.add_parser(
        "generate",
        help="render scenes and write referring expressions in RefCOCO's layout",
        description="Renders N simulated scenes (arm in view) and writes a REFER data root "
        "(REFER(DIR, 'refcoco', 'unc') loads it): DIR/refcoco/refs(unc).p, refs.json, "
        "instances.json, regions.json, absent.json, and DIR/images/mscoco/{images,depth,ignore}/"
        "train2014/; splits train, val, testA (the target has no look-alike of its category and "
        "colour) and testB (it has one).",
    )
    generate.add_argument("--scenes", type=int, required=True, help="number of scenes (>= 1)")
    generate.add_argument("--out", required=True, metavar="DIR", help="new folder to write")
    generate.add_argument("--workers", type=int, default=2, help="worker processes (2)")
    generate.add_argument("--seed", type=int, default=0, help="data-set seed (0)")
    generate.add_argument(
        "--stacked-every",
        type=int,
        default=0,
        metavar="N",
        help="every Nth scene has up to two objects set in or on others (0: none)",
    )
    generate.add_argument("--quiet", action="store_true", help="no progress bar")
    generate.set_defaults(func=run)


def _stop(signum: int, frame: FrameType | None) -> None:
    raise SystemExit(128 + signum)


def run(args: argparse.Namespace) -> int:
    # A terminated run unwinds like Ctrl-C, so the half-built set's temporary folder is removed.
    signal.signal(signal.SIGTERM, _stop)
    cfg = DatasetConfig(
        scenes=args.scenes,
        out=Path(args.out),
        workers=args.workers,
        seed=args.seed,
        stacked_every=args.stacked_every,
        progress=not args.quiet,
    )
    try:
        summary = generate_dataset(cfg)
    except OSError as exc:  # a read-only or full file system, a file where a folder must be
        why = (exc.strerror or str(exc)).lower()
        raise SimError(f"cannot write the data set to {cfg.out}: {why}.") from None
    images = ", ".join(f"{k} {v}" for k, v in sorted(summary.images.items()))
    refs = ", ".join(f"{k} {v}" for k, v in sorted(summary.refs.items()))
    print(
        f"wrote {cfg.scenes} scenes ({images}), {sum(summary.refs.values())} refs ({refs}), "
        f"{sum(summary.sentences.values())} expressions to {cfg.out} in {summary.seconds:.0f} s"
    )
    return 0
