"""`refground eval`: Prec@1 (IoU > 0.5) of the grounding pipeline, laid out as the paper's Table I.

    refground eval                          # generated test set (seed 1000), both proposal kinds
    refground eval --data DIR --split val --proposals gt --combine noisy-or --json
    refground eval --data DIR --calibrate   # clustering (val), "nothing fits" floors (train + val)
    refground eval --phrasings heldout      # the split's meanings in other words, per family
    refground eval --no-depth               # the same test split grounded from RGB alone (GT boxes)
    refground eval --sensor d435            # every image as a RealSense D435 would give it
    refground eval --data REFER_ROOT --dataset refcoco+ --split-by unc   # RefCOCO's own layout

Without --data a test set is generated once with a seed that training never uses and cached
under ~/.cache/refground/eval-<seed>-v<generator version>.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.bridge import TORCH_THREADS
from app.commands.bench import SENSORS
from app.errors import AppError
from grounding import COMBINES, DEFAULT_WEIGHTS, EVAL_SPLITS, check_weights
from grounding.data import DATASETS, SPLIT_BYS, RefDataset, load_dataset

if TYPE_CHECKING:
    from grounding.evaluate import FrameSource
    from grounding.probes import ProbeReport

# Training uses data-set seed 0 (grounding/train.py); the evaluation set's seed must differ.
EVAL_SEED = 1000
# The split of the evaluation set the "nothing fits" floors and the fit score are calibrated
# on: never the test split, and the shipped weights never trained on this set (val: 2,212
# expressions and 288 absent ones of the seed-1000 set).
CALIBRATION_SPLITS = ("val",)
EVAL_SCENES = 400
# The support relations' set (issue 30): scenes with objects in and on others, seeds of its own.
SUPPORT_SEED, SUPPORT_SCENES, SUPPORT_STACKS = 1003, 80, 2
PHRASINGS = ("generated", "heldout")


def eval_data(
    seed: int = EVAL_SEED, scenes: int = EVAL_SCENES, progress: bool = True, stacks: int = 0
) -> Path:
    """The cached generated evaluation set `cache_dir()/eval-<seed>-v<generator version>`, made
    on first use (a new version of the wording makes a new set); with `stacks`, a set whose
    scenes have up to that many objects in or on others (`-stacked` in its name)."""
    from grounding.meteor import cache_dir
    from sim.dataset import GENERATOR_VERSION, DatasetConfig, generate_dataset

    name = f"eval-{seed}-v{GENERATOR_VERSION}" + ("-stacked" if stacks else "")
    out = cache_dir() / name
    if not any((out / refs).is_file() for refs in ("refs.json", "refcoco/refs.json")):
        out.parent.mkdir(parents=True, exist_ok=True)
        cfg = DatasetConfig(scenes=scenes, out=out, seed=seed, progress=progress, stacks=stacks)
        generate_dataset(cfg)
    return out


def calibrate_all(
    data: Path,
    weights: Path,
    proposals: tuple[str, ...],
    progress: bool,
    ds: RefDataset | None = None,
) -> dict[str, Any]:
    """On the val split of `data` (or `ds`, loaded from it) the best relevancy-clustering
    variant, then on CALIBRATION_SPLITS the "nothing fits" floors for it; the values to put
    into GrounderConfig's defaults."""
    from grounding import Grounder, build_models
    from grounding.calibration import CLUSTER_GRID, calibrate, tune_clustering

    ds = ds or load_dataset(data)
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
        "fit_score": asdict(found.fit_score),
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
    parser.add_argument("--dataset", choices=DATASETS, default=DATASETS[0],
                        help="which refs of a REFER data root (refcoco)")  # fmt: skip
    parser.add_argument("--split-by", choices=SPLIT_BYS, default=SPLIT_BYS[0],
                        help="whose split of them: refs(<split-by>).p (unc)")  # fmt: skip
    parser.add_argument("--no-depth", action="store_true",
                        help="ground every image from RGB alone (ground-truth boxes)")  # fmt: skip
    parser.add_argument("--split", choices=EVAL_SPLITS, default="test", help="split (test)")
    parser.add_argument("--proposals", choices=("gt", "segment"), help="one column only")
    parser.add_argument("--combine", choices=COMBINES, help="one row kind only")
    parser.add_argument("--json", action="store_true", help="print the report as JSON")
    parser.add_argument(
        "--phrasings",
        choices=PHRASINGS,
        default=PHRASINGS[0],
        help="the split's own sentences (generated), or its meanings re-worded by the held-out "
        "phrasing generator that training never sees, reported per construction family",
    )
    parser.add_argument(
        "--sensor",
        choices=SENSORS,
        default=SENSORS[0],
        help="each image's colour and depth as this sensor gives them (sim/sensor.py: depth noise "
        "growing with distance squared, no reading at borders and in holes, colour drift, noise "
        "and JPEG), seeded by the image id; the truth boxes are the same (clean)",
    )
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
    if args.sensor != "clean" and args.calibrate:
        raise AppError("--calibrate calibrates on the stored images; drop --sensor.")
    check_weights(Path(args.weights))  # before the data set is made or read (minutes)
    data = Path(args.data) if args.data else eval_data(progress=not args.quiet)
    ds = load_dataset(data, args.split_by, dataset=args.dataset)
    # Torch loads once the data set and the weights were found (seconds): bad input is answered
    # at once.
    import torch

    from app.bridge.frames import sensor_frames
    from grounding.evaluate import EvalConfig, evaluate, format_table

    torch.set_num_threads(TORCH_THREADS)
    frames = sensor_frames(args.sensor)
    # Segmented proposals need depth: without it the table has the ground-truth column only.
    segment = ds.has_depth and not args.no_depth
    proposals = (args.proposals,) if args.proposals else ("gt", "segment") if segment else ("gt",)
    if args.phrasings == "heldout":
        return run_heldout(args, ds, proposals, frames)
    if args.calibrate:
        print(json.dumps(calibrate_all(data, Path(args.weights), proposals, not args.quiet, ds)))
        return 0
    cfg = EvalConfig(
        data=data,
        dataset=args.dataset,
        split_by=args.split_by,
        depth=not args.no_depth,
        split=args.split,
        proposals=proposals,
        combines=(args.combine,) if args.combine else COMBINES,
        weights=Path(args.weights),
        progress=not args.quiet,
    )
    report = evaluate(cfg, ds=ds, frames=frames)
    print(json.dumps(report.to_json()) if args.json else format_table(report))
    return 0


def run_heldout(
    args: argparse.Namespace, ds: RefDataset, proposals: tuple[str, ...], frames: FrameSource
) -> int:
    """`--phrasings heldout`: per-family Prec@1 and null rates on the re-worded split."""
    if args.calibrate:
        raise AppError("--calibrate works on the generated phrasings; drop --phrasings heldout.")
    # Imported here, so that no other command (training above all) loads the held-out generator.
    from app.bridge.heldout_eval import evaluate_heldout
    from grounding.probes import format_probe_table

    report = evaluate_heldout(
        ds,
        args.split,
        proposals,
        Path(args.weights),
        not args.no_depth,
        args.combine,
        not args.quiet,
        frames,
    )
    title = "Held-out phrasings (sim/dataset/heldout.py, never used in training)"
    support = None
    if not args.data and args.sensor == "clean" and not args.no_depth:
        support = run_support(args, proposals)
    if args.json:
        out = report.to_json()
        print(json.dumps(out if support is None else {**out, "support": support.to_json()}))
    else:
        print(format_probe_table(report, title))
        if support is not None:
            title = "Support relations (objects in and on others, sim/dataset/stacked.py)"
            print("\n" + format_probe_table(support, title))
    return 0


def run_support(args: argparse.Namespace, proposals: tuple[str, ...]) -> ProbeReport:
    """The support relations' probes on their own generated set (`eval_data` with stacks)."""
    from app.bridge.heldout_eval import evaluate_support

    data = eval_data(SUPPORT_SEED, SUPPORT_SCENES, not args.quiet, SUPPORT_STACKS)
    ds = load_dataset(data, args.split_by, dataset=args.dataset)
    return evaluate_support(ds, proposals, Path(args.weights), args.combine, not args.quiet)
