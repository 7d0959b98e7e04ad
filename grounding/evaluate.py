"""Prec@1 (IoU > 0.5) of the whole pipeline on a data set, in the layout of the paper's Table I,
with the UMD-RefExp-style baseline, ablations, per-kind rows and the "nothing fits" rate.

    report = evaluate(EvalConfig(data=Path("data/eval")))
    print(format_table(report))

Every expression is grounded once per proposal source (ground-truth boxes, or the RGB-D
segmentation; images without depth, and `depth=False`, take ground-truth boxes only); the
ablations reuse that pass's stage-1 losses and pair scores:
- ours: stage 1, relevancy clustering, stage 2 over the relevant regions (noisy-or / max);
- UMD-style: stage 2 over all proposals, each target with `baseline_contexts` (9) random
  context proposals plus the whole image (paper §IV; reference/grounding.md §1d);
- stage 1 alone: argmin caption loss (paper Eq. 2); stage 2 alone: all proposals, all pairs.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from tqdm import tqdm

from grounding.boxes import box_iou
from grounding.build import build_models
from grounding.config import COMBINES, DEFAULT_WEIGHTS, EVAL_SPLITS, check_combine
from grounding.data import Record, RefDataset, load_dataset
from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.grounder import Analysis, Grounder
from grounding.ranking import combine_pairs, predicted_tokens
from grounding.trainsets import read_frame

PROPOSAL_SOURCES = ("gt", "segment")
# Table rows in the paper's order, then the wider selections.
ROW_ORDER = ("val", "testA", "testB", "test", "train", "all")
# Expression kinds of our generated sets (sim/dataset/meaning.py KINDS; grounding reads only
# the data set, never sim), in the order the table lists them.
KINDS = (
    "appearance", "relation", "relations", "between", "image", "comparative", "ordinal", "robot",
    "speaker",
)  # fmt: skip
MIN_IOU = 0.5  # RefCOCO's hit criterion (paper §IV)
# What testA and testB hold: in our generated sets (sim/dataset/splits.py ref_split), and in
# RefCOCO and RefCOCO+ (UNC split: people, other objects; reference/grounding.md §2).
OUR_TEST_SPLITS = (
    "testA: targets with no look-alike (no other object of the same category and colour); "
    "testB: targets with a look-alike. Not RefCOCO's testA / testB (people / other objects)."
)
REFCOCO_TEST_SPLITS = "testA: expressions about people; testB: about all other objects."

# Table I of the paper (reference/seed-paper.tex): RefCOCO Prec@1 (%), (UMD RefExp, ours) with
# ground-truth proposals and with MCG proposals.
PAPER_TABLE_I = {
    "val": {"noisy-or": ((74.9, 76.5), (55.8, 57.1)), "max": ((73.7, 75.2), (55.2, 56.9))},
    "testA": {"noisy-or": ((74.4, 77.0), (57.4, 60.4)), "max": ((72.4, 75.4), (56.8, 59.4))},
    "testB": {"noisy-or": ((75.6, 75.7), (54.8, 54.3)), "max": ((74.6, 75.4), (53.9, 53.7))},
}


@dataclass(frozen=True)
class EvalConfig:
    """What to evaluate: a data set folder and split ("test" = testA + testB, "all" = every
    split), the proposal sources and combinations, the weights, and the baseline's context
    sample size (UMD RefExp samples 9 context pairs per target); dataset / split_by pick the
    refs of a REFER data root; depth False grounds every image from its RGB alone."""

    data: Path = Path("data/eval")
    dataset: str = "refcoco"
    split_by: str = "unc"
    depth: bool = True
    split: str = "test"
    proposals: tuple[str, ...] = PROPOSAL_SOURCES
    combines: tuple[str, ...] = COMBINES
    weights: Path = DEFAULT_WEIGHTS
    baseline_contexts: int = 9
    seed: int = 0
    progress: bool = False

    def __post_init__(self) -> None:
        if self.split not in EVAL_SPLITS:
            raise GroundingError(
                f"split must be one of {', '.join(EVAL_SPLITS)}, got {self.split!r}."
            )
        bad = [p for p in self.proposals if p not in PROPOSAL_SOURCES] or not self.proposals
        if bad:
            raise GroundingError(
                f"proposals must be among {', '.join(PROPOSAL_SOURCES)}, got {self.proposals}."
            )
        if not self.combines:
            raise GroundingError(f"combines must name at least one of {', '.join(COMBINES)}.")
        for c in self.combines:
            check_combine(c)
        if self.baseline_contexts < 1:
            raise GroundingError(f"baseline_contexts must be >= 1, got {self.baseline_contexts}.")


@dataclass
class Tally:
    """Hits out of trials."""

    hits: int = 0
    total: int = 0

    def add(self, hit: bool) -> None:
        self.hits += int(hit)
        self.total += 1

    @property
    def rate(self) -> float:
        return self.hits / self.total if self.total else math.nan


def new_tallies() -> defaultdict[str, Tally]:
    return defaultdict(Tally)


@dataclass
class EvalReport:
    """Tallies keyed by (split, method, proposals); kinds by (kind, proposals) for ours with
    the first combine; absent ("nothing fits" = target null) by proposals."""

    data: str
    split: str
    splits: list[str]
    methods: list[str]
    proposals: list[str]
    prec: defaultdict[str, Tally] = field(default_factory=new_tallies)
    kinds: defaultdict[str, Tally] = field(default_factory=new_tallies)
    absent: defaultdict[str, Tally] = field(default_factory=new_tallies)
    images: int = 0
    split_meaning: str = ""
    depth: bool = True
    sensor: str = ""

    def cell(self, split: str, method: str, proposals: str) -> Tally:
        return self.prec[f"{split}|{method}|{proposals}"]

    def to_json(self) -> dict[str, Any]:
        def rows(t: dict[str, Tally]) -> dict[str, dict[str, Any]]:
            return {k: {"prec": t[k].rate, "hits": t[k].hits, "total": t[k].total} for k in t}

        return {
            "data": self.data,
            "split": self.split,
            "images": self.images,
            "depth": self.depth,
            "sensor": self.sensor or None,
            "split_meaning": self.split_meaning,
            "prec@1": rows(self.prec),
            "kinds": rows(self.kinds),
            "nothing_fits": rows(self.absent),
            "paper_table_i": PAPER_TABLE_I,
        }


def frame_of(image: Record, depth: bool = True) -> Frame:
    """The Frame of a data-set image record, read exactly as training reads it; its depth is
    None (RGB only) when the image has no depth file or `depth` is False."""
    rgb, depth_m, K = read_frame(image)
    cam = image.get("camera") or {}
    T = np.asarray(cam.get("T_world_from_camera", np.eye(4)), dtype=np.float64)
    ignore = None
    if "ignore_path" in image:
        with Image.open(image["ignore_path"]) as im:
            ignore = np.asarray(im.convert("L")) > 0
    with_depth = depth and "depth_path" in image
    return Frame(rgb, depth_m if with_depth else None, K, T, ignore)


@dataclass(frozen=True)
class FrameSource:
    """How an evaluation reads its images: `read(image record, depth)` gives the Frame; `name`
    says in the report what the frames are ("" = as the data set stores them; a sensor model's
    name when `read` gives each image as that sensor would, which the caller supplies:
    grounding knows no sensor)."""

    name: str = ""
    read: Callable[[Record, bool], Frame] = frame_of


def split_meaning(ds: RefDataset) -> str:
    """What the data set's testA and testB hold, in words ("" where that is not known)."""
    if ds.generated:
        return OUR_TEST_SPLITS
    return REFCOCO_TEST_SPLITS if ds.dataset in ("refcoco", "refcoco+") else ""


def check_depth(cfg: EvalConfig, ds: RefDataset) -> None:
    """GroundingError when segmented proposals are asked for without depth to segment."""
    if "segment" not in cfg.proposals or (cfg.depth and ds.has_depth):
        return
    why = "--no-depth removes them" if not cfg.depth else f"not every image of {ds.root} has one"
    raise GroundingError(
        f"segmented proposals need depth images, and {why}: evaluate with --proposals gt."
    )


def _ref_splits(ref_split: str, selection: str) -> list[str]:
    """The table rows a ref of `ref_split` counts in, for a `selection` of splits."""
    if selection == "all":
        return [ref_split, "all"]
    if selection == "test":
        return [ref_split, "test"] if ref_split.startswith("test") else []
    return [ref_split] if ref_split == selection else []


def _absent_in(image_split: str, selection: str) -> bool:
    if selection == "all":
        return True
    if selection.startswith("test"):
        return image_split.startswith("test")
    return image_split == selection


def is_hit(box: np.ndarray, truth: list[float]) -> bool:
    return bool(box_iou(box[None], np.asarray(truth, dtype=float)[None])[0, 0] > MIN_IOU)


def gt_by_image(ds: RefDataset) -> dict[int, list[list[float]]]:
    boxes: dict[int, list[list[float]]] = defaultdict(list)
    for ann in ds.annotations.values():
        boxes[int(ann["image_id"])].append(ann["box"])
    return boxes


def _baseline_pairs(lp_all: np.ndarray, contexts: int, rng: np.random.Generator) -> np.ndarray:
    """(N, contexts + 1) pair log-probs with `contexts` random other proposals per target
    (all of them when fewer) plus the whole image, -inf padded."""
    n = len(lp_all)
    out = np.full((n, min(contexts, max(n - 1, 0)) + 1), -np.inf)
    for i in range(n):
        others = [j for j in range(n) if j != i]
        pick = rng.permutation(others)[:contexts] if len(others) > contexts else others
        out[i, : len(pick)] = lp_all[i, pick]
        out[i, -1] = lp_all[i, n]
    return out


def _pick(grounder: Grounder, a: Analysis, combine: str) -> np.ndarray | None:
    """The box the two-stage pipeline picks from one analysis (floors not judged), or None
    when no proposal is relevant."""
    if len(a.relevant) == 0:
        return None
    key, _ = grounder.rank(a, combine)
    return grounder.scene.boxes[a.relevant[int(np.argmax(key))]]


def ground_expressions(
    grounder: Grounder,
    sentences: Iterable[str],
    combines: tuple[str, ...],
    baseline_contexts: int,
    rng: np.random.Generator,
) -> list[dict[str, np.ndarray | None]]:
    """For each sentence on the loaded scene: the box each method picks (None = no answer)."""
    scene = grounder.scene
    out = []
    n = len(scene.boxes)
    all_idx = np.arange(n)
    for text in sentences:
        a = grounder.analyse(text)
        picks: dict[str, np.ndarray | None] = {}
        if n == 0:
            for c in combines:
                picks[f"ours/{c}"] = picks[f"umd/{c}"] = picks[f"stage2/{c}"] = None
            picks["stage1"] = None
            out.append(picks)
            continue
        fits = len(a.relevant) > 0 and not grounder.cfg.nothing_fits.unsupported(a.support)
        lp_all = grounder.pair_logprobs(a.tokens, all_idx)
        baseline = _baseline_pairs(lp_all, baseline_contexts, rng)
        length = predicted_tokens(a.tokens)
        for c in combines:
            picks[f"ours/{c}"] = _pick(grounder, a, c) if fits else None
            key, _ = combine_pairs(lp_all, length, c)
            picks[f"stage2/{c}"] = scene.boxes[int(np.argmax(key))]
            key, _ = combine_pairs(baseline, length, c)
            picks[f"umd/{c}"] = scene.boxes[int(np.argmax(key))]
        picks["stage1"] = scene.boxes[int(np.argmin(a.losses))]
        out.append(picks)
    return out


def _methods(combines: tuple[str, ...]) -> list[str]:
    return [
        *(f"ours/{c}" for c in combines),
        *(f"umd/{c}" for c in combines),
        "stage1",
        *(f"stage2/{c}" for c in combines),
    ]


def evaluate(
    cfg: EvalConfig,
    grounder: Grounder | None = None,
    ds: RefDataset | None = None,
    frames: FrameSource | None = None,
) -> EvalReport:
    """Ground every expression (and absent expression) of the selected split on its image as
    `frames` reads it (default: as stored); tally Prec@1."""
    frames = frames or FrameSource()
    ds = ds or load_dataset(cfg.data, cfg.split_by, dataset=cfg.dataset)
    check_depth(cfg, ds)
    grounder = grounder or Grounder(build_models(cfg.weights))
    rng = np.random.default_rng(cfg.seed)
    by_image: dict[int, list[tuple[Record, list[str]]]] = defaultdict(list)
    for ref in ds.refs:
        rows = _ref_splits(ref["split"], cfg.split)
        if rows:
            by_image[ref["image_id"]].append((ref, rows))
    absent_by_image: dict[int, list[str]] = defaultdict(list)
    for entry in ds.absent:
        if _absent_in(str(entry.get("split", "")), cfg.split):
            absent_by_image[int(entry["image_id"])].extend(entry["sentences"])
    image_ids = sorted(set(by_image) | set(absent_by_image))
    if not image_ids:
        raise GroundingError(f"{ds.root} has no expressions in split {cfg.split!r}.")
    found = {row for refs in by_image.values() for _, rows in refs for row in rows}
    splits = sorted(found, key=lambda s: ROW_ORDER.index(s) if s in ROW_ORDER else len(ROW_ORDER))
    report = EvalReport(
        str(ds.root), cfg.split, splits, _methods(cfg.combines), list(cfg.proposals)
    )
    report.split_meaning, report.depth, report.sensor = split_meaning(ds), cfg.depth, frames.name
    gt_boxes = gt_by_image(ds)
    for image_id in tqdm(image_ids, desc="eval", unit="image", disable=not cfg.progress):
        frame = frames.read(ds.images[image_id], cfg.depth)
        refs = by_image.get(image_id, [])
        sentences = [(ref, rows, s) for ref, rows in refs for s in ref["sentences"]]
        for source in cfg.proposals:
            grounder.load(frame, gt_boxes[image_id] if source == "gt" else None)
            texts = [s["sent"] for _, _, s in sentences]
            picks = ground_expressions(grounder, texts, cfg.combines, cfg.baseline_contexts, rng)
            for (ref, rows, s), pick in zip(sentences, picks, strict=True):
                truth = ds.annotations[ref["ann_id"]]["box"]
                for method, box in pick.items():
                    hit = box is not None and is_hit(box, truth)
                    for row in rows:
                        report.cell(row, method, source).add(hit)
                ours = pick[f"ours/{cfg.combines[0]}"]
                kind = s.get("kind") or "unknown"
                report.kinds[f"{kind}|{source}"].add(ours is not None and is_hit(ours, truth))
            for text in absent_by_image.get(image_id, []):
                report.absent[source].add(grounder.query(text).target is None)
        report.images += 1
    return report


def pct(t: Tally) -> str:
    return "   -  " if t.total == 0 else f"{100 * t.rate:6.1f}"


def format_table(report: EvalReport) -> str:
    """The report as text: Table I's layout (rows noisy-or / max per split, columns GT and
    segmented proposals, UMD-style baseline beside ours), then ablations, kinds, absent."""
    cols = report.proposals
    names = {"gt": "GT proposals", "segment": "Segmented proposals"}
    combines = [m.split("/", 1)[1] for m in report.methods if m.startswith("ours/")]
    width = 16 + 18 * len(cols)
    rgb_only = "" if report.depth else ", RGB only (depth removed)"
    rgb_only += f", as sensor {report.sensor} gives them" if report.sensor else ""
    lines = [
        f"Comprehension Prec@1 (%), IoU > {MIN_IOU}: {report.data}, split {report.split}, "
        f"{report.images} images{rgb_only}",
    ]
    if report.split_meaning and any(s in ("testA", "testB") for s in report.splits):
        lines.append(report.split_meaning)
    lines += [
        "-" * width,
        f"{'':16}" + "".join(f"{names[c]:^18}" for c in cols),
        f"{'Method':16}" + "".join(f"{'UMD-style':>10}{'Ours':>8}" for _ in cols),
    ]
    for split in report.splits:
        n = report.cell(split, f"ours/{combines[0]}", cols[0]).total
        lines.append(f"-- {split} ({n} expressions) ".ljust(width, "-"))
        for c in combines:
            cells = "".join(
                pct(report.cell(split, f"umd/{c}", p)).rjust(10)
                + pct(report.cell(split, f"ours/{c}", p)).rjust(8)
                for p in cols
            )
            lines.append(f"{c.capitalize():16}{cells}")
    last = report.splits[-1]
    lines += ["", f"Ablations on {last} (Prec@1 %):" + "".join(f"{names[c]:>22}" for c in cols)]
    ablations = [(f"two-stage, {c}", f"ours/{c}") for c in combines]
    ablations += [("stage 1 alone", "stage1")]
    ablations += [(f"stage 2 alone, {c}", f"stage2/{c}") for c in combines]
    for label, method in ablations:
        lines.append(
            f"  {label:30}" + "".join(f"{pct(report.cell(last, method, p)):>22}" for p in cols)
        )
    kinds = [k for k in KINDS if any(report.kinds[f"{k}|{p}"].total for p in cols)]
    lines += ["", f"Per kind, two-stage {combines[0]} (Prec@1 %):" if kinds else
              "Per kind: none (the expressions carry no kind, as RefCOCO's do not)."]  # fmt: skip
    for kind in kinds:
        cells = "".join(
            f"{pct(report.kinds[f'{kind}|{p}'])} ({report.kinds[f'{kind}|{p}'].total:4d})      "
            for p in cols
        )
        lines.append(f"  {kind:30}{cells}")
    absent = "".join(
        f"  {names[p]}: {pct(report.absent[p]).strip()} % of {report.absent[p].total}" for p in cols
    )
    lines += ["", f'"Nothing fits" (target null on absent.json):{absent}', ""]
    lines.append("Paper, Table I (RefCOCO, GT / MCG proposals; UMD RefExp, ours):")
    for split, rows in PAPER_TABLE_I.items():
        for c, ((u_gt, o_gt), (u_mcg, o_mcg)) in rows.items():
            lines.append(
                f"  {split:6} {c:9} GT {u_gt:5.1f} {o_gt:5.1f}   MCG {u_mcg:5.1f} {o_mcg:5.1f}"
            )
    return "\n".join(lines)
