"""`refground train [--data DIR] [--seed S] [--out DIR]`: train both networks (also under torchrun).

refground train --data data/refground --out runs/train            # writes runs/train/refground.pt
refground train --data data/refground --out runs/train --resume   # continue from its checkpoint
torchrun --nproc_per_node 2 -m app.cli train --data DIR --out DIR  # DDP, gloo on CPU
"""

from __future__ import annotations

import argparse
from pathlib import Path

from grounding import GroundingError
from grounding.config import CHECKPOINT, METRICS, WEIGHTS, TrainConfig, dataset_root
from grounding.data import DATASETS, SPLIT_BYS
from grounding.weights_file import load_state

_DEFAULTS = TrainConfig()


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train the region encoder, captioner and spatial model",
        description="Trains stage 1 (encoder + captioner on region descriptions), then stage 2 "
        "(spatial model on referring expressions) and writes OUT/refground.pt (the weights), "
        "OUT/checkpoint.pt (each epoch, for --resume) and OUT/metrics.json.",
    )
    parser.add_argument("--data", default=str(_DEFAULTS.data), metavar="DIR",
                        help=f"data set folder or REFER data root ({_DEFAULTS.data})")  # fmt: skip
    parser.add_argument("--dataset", choices=DATASETS, default=_DEFAULTS.dataset,
                        help=f"which refs of a REFER data root ({_DEFAULTS.dataset})")  # fmt: skip
    parser.add_argument("--split-by", choices=SPLIT_BYS, default=_DEFAULTS.split_by,
                        help=f"refs(<split-by>).p of it ({_DEFAULTS.split_by})")  # fmt: skip
    parser.add_argument("--out", default=str(_DEFAULTS.out), metavar="DIR",
                        help=f"output folder ({_DEFAULTS.out})")  # fmt: skip
    parser.add_argument("--seed", type=int, default=_DEFAULTS.seed, help="random seed (0)")
    parser.add_argument("--epochs", type=int, metavar="N", help="epochs of both stages")
    parser.add_argument("--caption-epochs", type=int, metavar="N",
                        help=f"stage-1 epochs ({_DEFAULTS.caption_epochs})")  # fmt: skip
    parser.add_argument("--spatial-epochs", type=int, metavar="N",
                        help=f"stage-2 epochs ({_DEFAULTS.spatial_epochs})")  # fmt: skip
    parser.add_argument("--spatial-lr-decay", type=float, metavar="G",
                        help=f"stage-2 rate factor per epoch ({_DEFAULTS.lr_decay})")  # fmt: skip
    parser.add_argument("--threads", type=int, default=_DEFAULTS.threads,
                        help=f"torch threads per process ({_DEFAULTS.threads})")  # fmt: skip
    parser.add_argument("--resume", action="store_true", help="continue from OUT/checkpoint.pt")
    parser.add_argument("--quiet", action="store_true", help="no progress bars")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    caption = args.caption_epochs if args.caption_epochs is not None else args.epochs
    spatial = args.spatial_epochs if args.spatial_epochs is not None else args.epochs
    cfg = TrainConfig(
        data=Path(args.data),
        dataset=args.dataset,
        split_by=args.split_by,
        out=Path(args.out),
        seed=args.seed,
        caption_epochs=_DEFAULTS.caption_epochs if caption is None else caption,
        spatial_epochs=_DEFAULTS.spatial_epochs if spatial is None else spatial,
        spatial_lr_decay=args.spatial_lr_decay,
        threads=args.threads,
        resume=args.resume,
        progress=not args.quiet,
    )
    check_out(cfg.out, cfg.resume)
    dataset_root(cfg.data)
    from grounding.train import train  # torch loads once the options were found good

    metrics = train(cfg)
    if "seconds" in metrics:  # rank 0 under torchrun
        # Appearance expressions where the set records kinds; every expression where it does
        # not (RefCOCO's sentences have no kind), and "-" where val has none at all.
        argmin = metrics["val_caption_argmin"]
        which = "appearance" if "appearance" in argmin else "all"
        stage1 = _rate(argmin.get(which))
        stage2 = _rate(metrics["val_spatial"]["noisy-or"].get("all"))
        size = (cfg.out / WEIGHTS).stat().st_size / 1e6
        print(
            f"wrote {cfg.out / WEIGHTS} ({size:.1f} MB) in {metrics['seconds']:.0f} s; val with "
            f"GT boxes: stage-1 argmin {stage1} ({which}), stage-2 noisy-or {stage2}; "
            f"details in {cfg.out / METRICS}"
        )
    return 0


def check_out(out: Path, resume: bool) -> None:
    """GroundingError, before any work, when --out cannot be the output folder (a file is
    there, or a file where a parent folder should be) or, with --resume, its checkpoint is not
    one (refused in one line of our own, as `load_state` words it)."""
    for folder in (out, *out.parents):
        if folder.exists() and not folder.is_dir():
            raise GroundingError(f"--out {out}: {folder} is a file; give a folder.")
    checkpoint = out / CHECKPOINT
    if resume and checkpoint.is_file():
        load_state(checkpoint, "training checkpoint")


def _rate(value: float | None) -> str:
    """A validation accuracy to three places, "-" when the split had nothing to measure."""
    return "-" if value is None else f"{value:.3f}"
