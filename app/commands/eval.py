"""`refground eval`: Prec@1 (IoU > 0.5) of the grounding pipeline, laid out as the paper's Table I.

    refground eval                          # generated test set (seed 1000), both proposal kinds
    refground eval --data DIR --split val --proposals gt --combine noisy-or --json
    refground eval --data DIR --calibrate   # clustering (val), "nothing fits" floors (train + val)

Without --data a test set is generated once with a seed that training never uses and cached
under ~/.cache/refground/eval-<seed>.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import Any

import torch

from app.commands.ground import TORCH_THREADS
from grounding.build import DEFAULT_WEIGHTS, build_models
from grounding.data import load_dataset
from grounding.evaluate import (
    CLUSTER_GRID,
    EVAL_SPLITS,
    EvalConfig,
    calibrate,
    evaluate,
    format_table,
    tune_clustering,
)
from grounding.grounder import COMBINES, Grounder
from grounding.meteor import cache_dir
from sim.dataset import DatasetConfig, generate_dataset

# Training uses data-set seed 0 (grounding/train.py); the evaluation set's seed must differ.
EVAL_SEED = 1000
# The splits of the evaluation set the "nothing fits" floors are calibrated on: never the test
# split, and the shipped weights never trained on this set. val alone holds 143 absent
# expressions, too few for a 0.5 % budget: floors chosen on val nulled 0.49 % of the correct
# val answers but 0.68 % of the train split's.
CALIBRATION_SPLITS = ("train", "val")
EVAL_SCENES = 400


def eval_data(seed: int = EVAL_SEED, scenes: int = EVAL_SCENES, progress: bool = True) -> Path:
    """The cached generated evaluation set `cache_dir()/eval-<seed>`, made on first use."""
    out = cache_dir() / f"eval-{seed}"
    if not (out / "refs.json").is_file():
        out.parent.mkdir(parents=True, exist_ok=True)
        generate_dataset(DatasetConfig(scenes=scenes, out=out, seed=seed, progress=progress))
    return out


def calibrate_all(
    data: Path, weights: Path, proposals: tuple[str, ...], progress: bool
) -> dict[str, Any]:
    """On the val split of `data` the best relevancy-clustering variant, then on
    CALIBRATION_SPLITS the "nothing fits" floors for it; the values to put into
    GrounderConfig's defaults."""
    ds = load_dataset(data)
    grounder = Grounder(build_models(weights))
    ranked = tune_clustering(ds, grounder, "val", proposals, progress=progress)
    best = ranked[0][0]
    grounder = Grounder(grounder.models, replace(grounder.cfg, cluster=best))
    found = calibrate(ds, grounder, CALIBRATION_SPLITS, proposals, progress=progress)
    return {
        "cluster": asdict(best),
        "val_prec": ranked[0][1],
        "ingress_val_prec": next(p for c, p in ranked if c == CLUSTER_GRID[0]),
        "nothing_fits": asdict(found.floors),
        "correct_nulled": found.lost,
        "absent_nulled": found.caught,
        "positives": found.positives,
        "absent": found.absent,
    }


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "eval",
        help="Prec@1 of the grounding pipeline, as the paper's Table I",
        description="Grounds every expression of a split with ground-truth and segmented "
        "proposals, with noisy-or and max, beside the UMD-RefExp-style baseline and the "
        "stage-1 / stage-2 ablations; also per expression kind and the 'nothing fits' rate.",
    )
    parser.add_argument("--data", metavar="DIR", help="data set (default: generated, seed 1000)")
    parser.add_argument("--split", choices=EVAL_SPLITS, default="test", help="split (test)")
    parser.add_argument("--proposals", choices=("gt", "segment"), help="one column only")
    parser.add_argument("--combine", choices=COMBINES, help="one row kind only")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument("--weights", metavar="FILE", default=str(DEFAULT_WEIGHTS))
    parser.add_argument(
        "--calibrate",
        action="store_true",
        help="instead: choose the clustering variant and the 'nothing fits' floors on the "
        "val split and print them (JSON)",
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    torch.set_num_threads(TORCH_THREADS)
    data = Path(args.data) if args.data else eval_data(progress=not args.quiet)
    proposals = (args.proposals,) if args.proposals else ("gt", "segment")
    if args.calibrate:
        print(json.dumps(calibrate_all(data, Path(args.weights), proposals, not args.quiet)))
        return 0
    cfg = EvalConfig(
        data=data,
        split=args.split,
        proposals=proposals,
        combines=(args.combine,) if args.combine else COMBINES,
        weights=Path(args.weights),
        progress=not args.quiet,
    )
    report = evaluate(cfg)
    print(json.dumps(report.to_json()) if args.json else format_table(report))
    return 0
