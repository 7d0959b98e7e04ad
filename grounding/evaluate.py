"""Prec@1 (IoU > 0.5) of the whole pipeline on a data set, in the layout of the paper's Table I,
with the UMD-RefExp-style baseline, ablations, per-kind rows and the "nothing fits" rate.

    report = evaluate(EvalConfig(data=Path("data/eval")))
    print(format_table(report))

Every expression is grounded once per proposal source (ground-truth boxes, or the RGB-D
segmentation); the ablations reuse that pass's stage-1 losses and pair scores:
- ours: stage 1, relevancy clustering, stage 2 over the relevant regions (noisy-or / max);
- UMD-style: stage 2 over all proposals, each target with `baseline_contexts` (9) random
  context proposals plus the whole image (paper §IV; reference/grounding.md §1d);
- stage 1 alone: argmin caption loss (paper Eq. 2); stage 2 alone: all proposals, all pairs.
"""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from tqdm import tqdm

from grounding.boxes import box_iou
from grounding.build import DEFAULT_WEIGHTS, build_models
from grounding.clustering import ANCHORS, ClusterConfig
from grounding.data import Record, RefDataset, load_dataset
from grounding.errors import GroundingError
from grounding.frame import Frame
from grounding.grounder import (
    COMBINES,
    Analysis,
    Grounder,
    NothingFits,
    check_combine,
    combine_pairs,
    predicted_tokens,
)
from grounding.trainsets import read_frame

PROPOSAL_SOURCES = ("gt", "segment")
EVAL_SPLITS = ("val", "testA", "testB", "test", "all")
# Table rows in the paper's order, then the wider selections.
ROW_ORDER = ("val", "testA", "testB", "test", "train", "all")
KINDS = ("appearance", "relation", "image", "ordinal", "robot")
MIN_IOU = 0.5  # RefCOCO's hit criterion (paper §IV)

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
    sample size (UMD RefExp samples 9 context pairs per target)."""

    data: Path = Path("data/eval")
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


def _tallies() -> defaultdict[str, Tally]:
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
    prec: defaultdict[str, Tally] = field(default_factory=_tallies)
    kinds: defaultdict[str, Tally] = field(default_factory=_tallies)
    absent: defaultdict[str, Tally] = field(default_factory=_tallies)
    images: int = 0

    def cell(self, split: str, method: str, proposals: str) -> Tally:
        return self.prec[f"{split}|{method}|{proposals}"]

    def to_json(self) -> dict[str, Any]:
        def rows(t: dict[str, Tally]) -> dict[str, dict[str, Any]]:
            return {k: {"prec": t[k].rate, "hits": t[k].hits, "total": t[k].total} for k in t}

        return {
            "data": self.data,
            "split": self.split,
            "images": self.images,
            "prec@1": rows(self.prec),
            "kinds": rows(self.kinds),
            "nothing_fits": rows(self.absent),
            "paper_table_i": PAPER_TABLE_I,
        }


def frame_of(image: Record) -> Frame:
    """The Frame of a data-set image record, read exactly as training reads it."""
    rgb, depth, K = read_frame(image)
    cam = image.get("camera") or {}
    T = np.asarray(cam.get("T_world_from_camera", np.eye(4)), dtype=np.float64)
    ignore = None
    if "ignore_path" in image:
        with Image.open(image["ignore_path"]) as im:
            ignore = np.asarray(im.convert("L")) > 0
    return Frame(rgb=rgb, depth=depth, K=K, T_world_from_camera=T, ignore=ignore)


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


def _hit(box: np.ndarray, truth: list[float]) -> bool:
    return bool(box_iou(box[None], np.asarray(truth, dtype=float)[None])[0, 0] > MIN_IOU)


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
    key, _ = combine_pairs(a.pair_logprobs, predicted_tokens(a.tokens), combine)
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
        fits = len(a.relevant) > 0 and grounder.fits(a)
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
    cfg: EvalConfig, grounder: Grounder | None = None, ds: RefDataset | None = None
) -> EvalReport:
    """Ground every expression (and absent expression) of the selected split; tally Prec@1."""
    ds = ds or load_dataset(cfg.data)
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
    gt_boxes = _gt_by_image(ds)
    for image_id in tqdm(image_ids, desc="eval", unit="image", disable=not cfg.progress):
        frame = frame_of(ds.images[image_id])
        refs = by_image.get(image_id, [])
        sentences = [(ref, rows, s) for ref, rows in refs for s in ref["sentences"]]
        for source in cfg.proposals:
            grounder.load(frame, gt_boxes[image_id] if source == "gt" else None)
            texts = [s["sent"] for _, _, s in sentences]
            picks = ground_expressions(grounder, texts, cfg.combines, cfg.baseline_contexts, rng)
            for (ref, rows, s), pick in zip(sentences, picks, strict=True):
                truth = ds.annotations[ref["ann_id"]]["box"]
                for method, box in pick.items():
                    hit = box is not None and _hit(box, truth)
                    for row in rows:
                        report.cell(row, method, source).add(hit)
                ours = pick[f"ours/{cfg.combines[0]}"]
                kind = s.get("kind") or "unknown"
                report.kinds[f"{kind}|{source}"].add(ours is not None and _hit(ours, truth))
            for text in absent_by_image.get(image_id, []):
                report.absent[source].add(grounder.query(text).target is None)
        report.images += 1
    return report


def _pct(t: Tally) -> str:
    return "   -  " if t.total == 0 else f"{100 * t.rate:6.1f}"


def format_table(report: EvalReport) -> str:
    """The report as text: Table I's layout (rows noisy-or / max per split, columns GT and
    segmented proposals, UMD-style baseline beside ours), then ablations, kinds, absent."""
    cols = report.proposals
    names = {"gt": "GT proposals", "segment": "Segmented proposals"}
    combines = [m.split("/", 1)[1] for m in report.methods if m.startswith("ours/")]
    width = 16 + 18 * len(cols)
    lines = [
        f"Comprehension Prec@1 (%), IoU > {MIN_IOU}: {report.data}, split {report.split}, "
        f"{report.images} images",
        "-" * width,
        f"{'':16}" + "".join(f"{names[c]:^18}" for c in cols),
        f"{'Method':16}" + "".join(f"{'UMD-style':>10}{'Ours':>8}" for _ in cols),
    ]
    for split in report.splits:
        n = report.cell(split, f"ours/{combines[0]}", cols[0]).total
        lines.append(f"-- {split} ({n} expressions) ".ljust(width, "-"))
        for c in combines:
            cells = "".join(
                _pct(report.cell(split, f"umd/{c}", p)).rjust(10)
                + _pct(report.cell(split, f"ours/{c}", p)).rjust(8)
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
            f"  {label:30}" + "".join(f"{_pct(report.cell(last, method, p)):>22}" for p in cols)
        )
    lines += ["", f"Per kind, two-stage {combines[0]} (Prec@1 %):"]
    kinds = [k for k in KINDS if any(report.kinds[f"{k}|{p}"].total for p in cols)]
    for kind in kinds:
        cells = "".join(
            f"{_pct(report.kinds[f'{kind}|{p}'])} ({report.kinds[f'{kind}|{p}'].total:4d})      "
            for p in cols
        )
        lines.append(f"  {kind:30}{cells}")
    absent = "".join(
        f"  {names[p]}: {_pct(report.absent[p]).strip()} % of {report.absent[p].total}"
        for p in cols
    )
    lines += ["", f'"Nothing fits" (target null on absent.json):{absent}', ""]
    lines.append("Paper, Table I (RefCOCO, GT / MCG proposals; UMD RefExp, ours):")
    for split, rows in PAPER_TABLE_I.items():
        for c, ((u_gt, o_gt), (u_mcg, o_mcg)) in rows.items():
            lines.append(
                f"  {split:6} {c:9} GT {u_gt:5.1f} {o_gt:5.1f}   MCG {u_mcg:5.1f} {o_mcg:5.1f}"
            )
    return "\n".join(lines)


# The relevancy-clustering variants `tune_clustering` compares on the val split: INGRESS's
# (the first: top 10, METEOR and loss alike, the cluster of the point nearest (1, 1), the
# whole query only) and, with the clusters of the query's caption phrases, variants that weigh
# METEOR less, anchor on the best loss, keep hardly differing scores together, or add the
# near-best losses (ClusterConfig explains each).
CLUSTER_GRID = (
    ClusterConfig(phrases=False),
    *(
        ClusterConfig(
            meteor_weight=w,
            anchor=a,
            loss_scale=scale,
            merge_distance=merge,
            near_loss=near,
        )
        for w in (1.0, 0.5)
        for a in ANCHORS
        for scale, merge in ((0.0, 0.0), (2.0, 0.2))
        for near in (0.0, 1.0)
    ),
)


def _gt_by_image(ds: RefDataset) -> dict[int, list[list[float]]]:
    boxes: dict[int, list[list[float]]] = defaultdict(list)
    for ann in ds.annotations.values():
        boxes[int(ann["image_id"])].append(ann["box"])
    return boxes


def tune_clustering(
    ds: RefDataset,
    grounder: Grounder,
    split: str = "val",
    proposals: tuple[str, ...] = PROPOSAL_SOURCES,
    grid: tuple[ClusterConfig, ...] = CLUSTER_GRID,
    progress: bool = False,
) -> list[tuple[ClusterConfig, float]]:
    """Prec@1 of the two-stage pipeline (the grounder's combine, floors off) on `split` for
    each clustering variant of `grid`, best first; never on a test split."""
    if split.startswith("test"):
        raise GroundingError("tune on the val (or train) split, never on a test split.")
    refs = [r for r in ds.refs if r["split"] == split]
    gt_boxes = _gt_by_image(ds)
    hits = np.zeros(len(grid))
    total = 0
    images = sorted({r["image_id"] for r in refs})
    for image_id in tqdm(images, desc="tune", unit="image", disable=not progress):
        frame = frame_of(ds.images[image_id])
        for source in proposals:
            grounder.load(frame, gt_boxes[image_id] if source == "gt" else None)
            boxes = grounder.scene.boxes
            for ref in (r for r in refs if r["image_id"] == image_id):
                truth = ds.annotations[ref["ann_id"]]["box"]
                for s in ref["sentences"]:
                    total += 1
                    if len(boxes) == 0:
                        continue
                    tokens, active, losses, meteors = grounder.stage1(s["sent"])
                    phrases = grounder.phrase_scores(tokens, active)
                    for v, cfg in enumerate(grid):
                        _, rel = grounder.relevant(tokens, active, losses, meteors, cfg, phrases)
                        key, _ = combine_pairs(
                            grounder.pair_logprobs(tokens, rel),
                            predicted_tokens(tokens),
                            grounder.cfg.combine,
                        )
                        hits[v] += _hit(boxes[rel[int(np.argmax(key))]], truth)
    if total == 0:
        raise GroundingError(f"split {split!r} of {ds.root} has no expressions to tune on.")
    ranked = sorted(zip(grid, hits / total, strict=True), key=lambda p: -p[1])
    return [(cfg, float(prec)) for cfg, prec in ranked]


@dataclass(frozen=True)
class Calibration:
    """The floors chosen on a split, and what they cost: the share of correctly grounded
    expressions they null (`lost`), and the share of absent expressions they null (`caught`)."""

    floors: NothingFits
    positives: int
    absent: int
    lost: float
    caught: float


def calibrate(
    ds: RefDataset,
    grounder: Grounder,
    splits: tuple[str, ...] = ("val",),
    proposals: tuple[str, ...] = PROPOSAL_SOURCES,
    budget: float = 0.005,
    progress: bool = False,
) -> Calibration:
    """Floors for `NothingFits` from the expressions of `splits` (never a test split): those
    that null the most absent expressions while nulling at most `budget` of the correctly
    grounded ones.

    Features per expression (`Analysis.fit_scores`) come from the grounder's pipeline with
    its floors disabled; an expression counts as correctly grounded when its pick is a hit.
    """
    if not splits or any(split.startswith("test") for split in splits):
        raise GroundingError("calibrate on the val (or train) split, never on a test split.")
    open_grounder = Grounder(
        grounder.models, replace(grounder.cfg, nothing_fits=NothingFits.open())
    )
    refs = [r for r in ds.refs if r["split"] in splits]
    absent = [a for a in ds.absent if a.get("split") in splits]
    gt_boxes = _gt_by_image(ds)
    image_ids = sorted({r["image_id"] for r in refs} | {int(a["image_id"]) for a in absent})
    pos: list[tuple[float, ...]] = []
    neg: list[tuple[float, ...]] = []
    for image_id in tqdm(image_ids, desc="calibrate", unit="image", disable=not progress):
        frame = frame_of(ds.images[image_id])
        for source in proposals:
            open_grounder.load(frame, gt_boxes[image_id] if source == "gt" else None)
            if len(open_grounder.scene.boxes) == 0:
                continue
            for ref in (r for r in refs if r["image_id"] == image_id):
                truth = ds.annotations[ref["ann_id"]]["box"]
                for s in ref["sentences"]:
                    # One analysis gives both the pick (what `query` answers with open floors)
                    # and the features: `query` would analyse the sentence again.
                    analysis = open_grounder.analyse(s["sent"])
                    pick = _pick(open_grounder, analysis, open_grounder.cfg.combine)
                    if pick is not None and _hit(pick, truth):
                        pos.append(analysis.fit_scores())
            for a in (a for a in absent if int(a["image_id"]) == image_id):
                neg += [open_grounder.analyse(text).fit_scores() for text in a["sentences"]]
    if not pos or not neg:
        raise GroundingError(
            f"splits {', '.join(splits)} of {ds.root} have too few expressions to calibrate."
        )
    return choose_floors(np.array(pos), np.array(neg), budget)


def choose_floors(pos: np.ndarray, neg: np.ndarray, budget: float) -> Calibration:
    """Grid search over NothingFits floors taken from the tails of the correct positives'
    features (P, F) (best loss, then log-probs: pair mean, its least likely word, phrase and
    word support; F = 2 .. 5, the floors beyond F stay off): the most absent negatives (Q, F)
    nulled with at most `budget` of the positives nulled; among equals the loosest floors
    (fewest positives nulled)."""
    n_features = pos.shape[1]
    # Per feature, the floors tried are the positives' tail quantiles up to the budget (in
    # 21 steps: steps of 0.25 % up to 5 % caught 81.8 % of the absent expressions of the
    # evaluation set's train and val splits, these 85.5 %), and off (inf); signs make every
    # feature null when above its floor (the loss already does).
    tail = np.linspace(0.0, budget, 21)
    side = np.array([1.0] + [-1.0] * (n_features - 1))
    pos, neg = pos * side, neg * side
    grids = [np.append(np.quantile(pos[:, k], 1.0 - tail), np.inf) for k in range(n_features)]
    nulled_pos = [pos[:, k][None] > g[:, None] for k, g in enumerate(grids)]
    nulled_neg = [neg[:, k][None] > g[:, None] for k, g in enumerate(grids)]
    best: tuple[float, float, tuple[float, ...]] | None = None
    head = n_features - 2
    for picks in np.ndindex(*(len(g) for g in grids[:head])):
        pos_head = np.zeros(len(pos), dtype=bool)
        neg_head = np.zeros(len(neg), dtype=bool)
        for k, i in enumerate(picks):
            pos_head |= nulled_pos[k][i]
            neg_head |= nulled_neg[k][i]
        # (c, d, P) for every pair of floors on the last two features at once.
        pos_all = pos_head | nulled_pos[head][:, None] | nulled_pos[head + 1][None]
        lost = pos_all.mean(axis=2)
        neg_all = neg_head | nulled_neg[head][:, None] | nulled_neg[head + 1][None]
        caught = np.where(lost <= budget, neg_all.mean(axis=2), -1.0)
        c, d = np.unravel_index(int(np.argmax(caught - 1e-6 * lost)), caught.shape)
        if caught[c, d] < 0:
            continue
        key = (float(caught[c, d]), float(lost[c, d]))
        if best is None or (key[0], -key[1]) > (best[0], -best[1]):
            values = [grids[k][i] for k, i in enumerate(picks)]
            values += [grids[head][c], grids[head + 1][d]]
            best = (key[0], key[1], tuple(float(v * k) for v, k in zip(values, side, strict=True)))
    assert best is not None  # the open floors (inf, -inf, ...) null nothing
    share_caught, share_lost, chosen = best
    floors = replace(NothingFits.open(), **dict(zip(_FLOOR_NAMES, chosen, strict=False)))
    return Calibration(floors, len(pos), len(neg), share_lost, share_caught)


_FLOOR_NAMES = tuple(f.name for f in fields(NothingFits))
