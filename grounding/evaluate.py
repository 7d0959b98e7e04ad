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
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image
from sklearn.linear_model import LogisticRegression
from tqdm import tqdm

from grounding.boxes import box_iou
from grounding.build import build_models
from grounding.clustering import ANCHORS, ClusterConfig
from grounding.config import COMBINES, DEFAULT_WEIGHTS, EVAL_SPLITS, check_combine
from grounding.data import Record, RefDataset, load_dataset
from grounding.errors import GroundingError
from grounding.fit import FEATURES, Answer, FitScore, NothingFits, Support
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
    split_meaning: str = ""
    depth: bool = True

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
    cfg: EvalConfig, grounder: Grounder | None = None, ds: RefDataset | None = None
) -> EvalReport:
    """Ground every expression (and absent expression) of the selected split; tally Prec@1."""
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
    report.split_meaning, report.depth = split_meaning(ds), cfg.depth
    gt_boxes = _gt_by_image(ds)
    for image_id in tqdm(image_ids, desc="eval", unit="image", disable=not cfg.progress):
        frame = frame_of(ds.images[image_id], cfg.depth)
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
    rgb_only = "" if report.depth else ", RGB only (depth removed)"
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
    kinds = [k for k in KINDS if any(report.kinds[f"{k}|{p}"].total for p in cols)]
    lines += ["", f"Per kind, two-stage {combines[0]} (Prec@1 %):" if kinds else
              "Per kind: none (the expressions carry no kind, as RefCOCO's do not)."]  # fmt: skip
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
    """Prec@1 of the two-stage pipeline (the grounder's ranking, floors off) on `split` for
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
                    described = grounder.described_phrases(tokens)
                    for v, cfg in enumerate(grid):
                        _, rel = grounder.relevant(tokens, active, losses, meteors, cfg, phrases)
                        key, _ = grounder.rank_pairs(
                            grounder.pair_logprobs(tokens, rel),
                            tokens,
                            grounder.target_losses(described, rel, losses),
                        )
                        hits[v] += _hit(boxes[rel[int(np.argmax(key))]], truth)
    if total == 0:
        raise GroundingError(f"split {split!r} of {ds.root} has no expressions to tune on.")
    ranked = sorted(zip(grid, hits / total, strict=True), key=lambda p: -p[1])
    return [(cfg, float(prec)) for cfg, prec in ranked]


@dataclass(frozen=True)
class Calibration:
    """The floors and the fit score chosen on a split, and what the floors cost: the share of
    correctly grounded expressions they null (`lost`), and the share of absent expressions
    they null (`caught`)."""

    floors: NothingFits
    fit_score: FitScore
    positives: int
    absent: int
    lost: float
    caught: float


@dataclass(frozen=True)
class CalibrationSample:
    """One calibration expression: its support, its pick (`Answer`), whether the pick is
    right (False for absent expressions), and whether it is an absent one."""

    support: Support
    answer: Answer
    right: bool
    absent: bool

    def features(self) -> tuple[float, ...]:
        return self.support.features(self.answer)


def _sample(grounder: Grounder, text: str, truth: list[float] | None) -> CalibrationSample | None:
    a = grounder.analyse(text)
    if len(a.relevant) == 0:
        return None
    key, prob = grounder.rank(a)
    best = int(np.argmax(key))
    right = truth is not None and _hit(grounder.scene.boxes[a.relevant[best]], truth)
    return CalibrationSample(a.support, Answer.of(a.target_losses, key, prob), right, truth is None)


def calibrate(
    ds: RefDataset,
    grounder: Grounder,
    splits: tuple[str, ...] = ("val",),
    proposals: tuple[str, ...] = PROPOSAL_SOURCES,
    budget: float = 0.01,
    progress: bool = False,
) -> Calibration:
    """`NothingFits` floors and the `FitScore` from the expressions of `splits` (never a test
    split): the floors that null the most absent expressions while nulling at most `budget`
    of the correctly grounded ones (`choose_floors`), then a logistic regression of "the
    answer is right" on `Support.features` over every answer those floors let through."""
    if not splits or any(split.startswith("test") for split in splits):
        raise GroundingError("calibrate on the val (or train) split, never on a test split.")
    open_grounder = Grounder(
        grounder.models, replace(grounder.cfg, nothing_fits=NothingFits.open())
    )
    refs = [r for r in ds.refs if r["split"] in splits]
    absent = [a for a in ds.absent if a.get("split") in splits]
    gt_boxes = _gt_by_image(ds)
    image_ids = sorted({r["image_id"] for r in refs} | {int(a["image_id"]) for a in absent})
    samples: list[CalibrationSample] = []
    for image_id in tqdm(image_ids, desc="calibrate", unit="image", disable=not progress):
        frame = frame_of(ds.images[image_id])
        for source in proposals:
            open_grounder.load(frame, gt_boxes[image_id] if source == "gt" else None)
            if len(open_grounder.scene.boxes) == 0:
                continue
            for ref in (r for r in refs if r["image_id"] == image_id):
                truth = ds.annotations[ref["ann_id"]]["box"]
                for s in ref["sentences"]:
                    samples.append(_sample(open_grounder, s["sent"], truth))  # type: ignore[arg-type]
            for a in (a for a in absent if int(a["image_id"]) == image_id):
                samples += [_sample(open_grounder, text, None) for text in a["sentences"]]  # type: ignore[misc]
    kept = [s for s in samples if s is not None]
    pos = [s for s in kept if s.right]
    neg = [s for s in kept if s.absent]
    if not pos or not neg:
        raise GroundingError(
            f"splits {', '.join(splits)} of {ds.root} have too few expressions to calibrate."
        )
    floors, lost, caught = choose_floors(pos, neg, budget)
    through = [s for s in kept if not floors.unsupported(s.support)]
    return Calibration(floors, fit_logistic(through), len(pos), len(neg), lost, caught)


def _floor_features(samples: Sequence[CalibrationSample]) -> np.ndarray:
    """(S, 4): the lowest word evidence, the lowest phrase gap, the lowest evidence of a
    category noun (`NothingFits.min_noun`), and whether an unknown thing or nothing at all is
    named (inf there: always nulled)."""
    return np.array([
        (min(s.support.evidence, default=np.inf), min(s.support.phrase_gaps, default=np.inf),
         min((v for _, v in s.support.noun_evidence()), default=np.inf),
         np.inf if s.support.unknown or s.support.empty else 0.0)
        for s in samples
    ]).reshape(-1, 4)  # fmt: skip


def choose_floors(
    pos: Sequence[CalibrationSample], neg: Sequence[CalibrationSample], budget: float
) -> tuple[NothingFits, float, float]:
    """(floors, share of `pos` nulled, share of `neg` nulled): over a grid of floors on word
    evidence, phrase gaps and category nouns' evidence taken from the correct positives' lower
    tails (21 quantiles up to `budget` each, and off), the three that null the most absent
    negatives with at most `budget` of the positives nulled; among equals the ones nulling
    fewest positives. Each floor is then lowered half-way to the highest negative that only it
    catches (`_with_margin`): the grid's floor is the lowest positive itself, and a right answer
    of another set, a little less well borne, fell below it."""
    p, n = _floor_features(pos), _floor_features(neg)
    tail = np.linspace(0.0, budget, 21)
    grids = [np.append(np.quantile(p[:, k][np.isfinite(p[:, k])], tail), -np.inf) if
             np.isfinite(p[:, k]).any() else np.array([-np.inf]) for k in range(3)]  # fmt: skip
    best: tuple[float, float, float, float, float] | None = None
    for e in grids[0]:
        for g in grids[1]:
            for w in grids[2]:
                floor = np.array([e, g, w])
                lost = float(_nulled(p, floor).mean())
                if lost > budget:
                    continue
                caught = float(_nulled(n, floor).mean())
                if best is None or (caught, -lost) > (best[0], -best[1]):
                    best = (caught, lost, float(e), float(g), float(w))
    if best is None:  # unknown things alone cost more than the budget: floors off
        off = np.full(3, -np.inf)
        return NothingFits.open(), float(_nulled(p, off).mean()), float(_nulled(n, off).mean())
    floor = _with_margin(np.array(best[2:]), n)
    lost = float(_nulled(p, floor).mean())
    e, g, w = (float(v) for v in floor)
    return NothingFits(min_evidence=e, min_phrase=g, min_noun=w), lost, best[0]


def _nulled(x: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """(S,) whether floors (3,) null each sample of `_floor_features` rows `x`."""
    return (x[:, :3] < floor).any(axis=1) | (x[:, 3] > 0)


def _with_margin(floor: np.ndarray, n: np.ndarray) -> np.ndarray:
    """The floors (3,) each lowered to half-way between itself and the highest feature value
    (`_floor_features` rows `n`) of the negatives that it alone catches, one floor after the
    other, so that every negative caught stays caught; a floor no negative needs stays."""
    floor = floor.copy()
    for k in range(3):
        if not np.isfinite(floor[k]):
            continue
        others = (np.delete(n[:, :3] < floor, k, axis=1).any(axis=1)) | (n[:, 3] > 0)
        needed = (n[:, k] < floor[k]) & ~others
        if needed.any():
            floor[k] = 0.5 * (floor[k] + n[needed, k].max())
    return floor


def fit_logistic(samples: Sequence[CalibrationSample]) -> FitScore:
    """A FitScore fitted (scikit-learn's LogisticRegression) to whether each answer is right;
    the default FitScore when the samples hold only one class."""
    x = np.array([s.features() for s in samples]).reshape(-1, len(FEATURES))
    y = np.array([s.right for s in samples])
    if len(set(y.tolist())) < 2:
        return FitScore()
    model = LogisticRegression(C=1.0, max_iter=1000).fit(x, y)
    return FitScore(tuple(float(w) for w in model.coef_[0]), float(model.intercept_[0]))


# ---- Probes: any (image, sentence, truth, family) records, e.g. re-worded expressions ---------

ECE_BINS = 10  # expected calibration error over ten equal-width bins of score


@dataclass(frozen=True)
class Probe:
    """One expression to ground on an image of a loaded data set: its text, the truth box
    (XYXY pixels; None when it names nothing in the image) and the family it is counted in."""

    image_id: int
    text: str
    truth: tuple[float, float, float, float] | None
    family: str
    # What its words exclude (boxes), and the readings its typos should get ((typed, meant)).
    excluded: tuple[tuple[float, float, float, float], ...] = ()
    read_as: tuple[tuple[str, str], ...] = ()


@dataclass
class ProbeReport:
    """Tallies by "family|proposals": `prec` the target hits the truth (a null target is a
    miss), `null` the target is null, `ranked` candidates[0] hits (null or not); for the
    families of absent probes only `null`. By proposals: `correct_nulled`, of the probes ranked
    right those nulled; `scored`, (fit.score, best candidate right) pairs (empty while
    GroundingResult has no `fit`); by "family|proposals" too. `excluded_answer`: of the probes
    that exclude objects, those answered (target not null) with one of them; `read_right`: of
    the probes with typos, those whose every typo was read as meant (`GroundingResult.read_as`)."""

    data: str
    proposals: list[str]
    families: list[str]
    absent_families: list[str]
    prec: defaultdict[str, Tally] = field(default_factory=_tallies)
    null: defaultdict[str, Tally] = field(default_factory=_tallies)
    ranked: defaultdict[str, Tally] = field(default_factory=_tallies)
    correct_nulled: defaultdict[str, Tally] = field(default_factory=_tallies)
    excluded_answer: defaultdict[str, Tally] = field(default_factory=_tallies)
    read_right: defaultdict[str, Tally] = field(default_factory=_tallies)
    scored: defaultdict[str, list[tuple[float, bool]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    images: int = 0

    def overall(self, table: defaultdict[str, Tally], source: str) -> Tally:
        """The sum of `table`'s tallies over the present families, for one proposal source."""
        rows = [table[f"{f}|{source}"] for f in self.families]
        return Tally(sum(t.hits for t in rows), sum(t.total for t in rows))

    def ece(self, source: str) -> float | None:
        """Expected calibration error of fit.score, or None when no result had a `fit`."""
        pairs = self.scored.get(source)
        return expected_calibration_error(pairs) if pairs else None

    def to_json(self) -> dict[str, Any]:
        def rate(t: Tally) -> float | None:
            return None if t.total == 0 else t.rate

        def present(key: str) -> dict[str, Any]:
            t = self.prec[key]
            return {
                "prec": rate(t),
                "null": rate(self.null[key]),
                "ranked_first": rate(self.ranked[key]),
                "hits": t.hits,
                "total": t.total,
            }

        out: dict[str, Any] = {"data": self.data, "images": self.images, "proposals": {}}
        for p in self.proposals:
            overall = self.overall(self.prec, p)
            out["proposals"][p] = {
                "prec": rate(overall),
                "null": rate(self.overall(self.null, p)),
                "ranked_first": rate(self.overall(self.ranked, p)),
                "total": overall.total,
                "correct_nulled": rate(self.correct_nulled[p]),
                "ece": self.ece(p),
                "families": {f: present(f"{f}|{p}") for f in self.families},
                "absent": {
                    f: {"null": rate(self.null[f"{f}|{p}"]), "total": self.null[f"{f}|{p}"].total}
                    for f in self.absent_families
                },
                "excluded_answer": rate(self.excluded_answer[p]),
                "read_right": rate(self.read_right[p]),
                "family_ece": {f: self.ece(f"{f}|{p}") for f in self.families},
            }
        return out


def expected_calibration_error(pairs: Iterable[tuple[float, bool]], bins: int = ECE_BINS) -> float:
    """sum over score bins of (bin share) x |right rate - mean score| (Guo et al. 2017's ECE);
    a score of 1 falls in the last bin."""
    arr = np.array([(float(s), float(r)) for s, r in pairs]).reshape(-1, 2)
    if len(arr) == 0:
        return math.nan
    which = np.minimum((np.clip(arr[:, 0], 0.0, 1.0) * bins).astype(int), bins - 1)
    total = 0.0
    for b in range(bins):
        inside = arr[which == b]
        if len(inside):
            total += len(inside) / len(arr) * abs(inside[:, 1].mean() - inside[:, 0].mean())
    return float(total)


def evaluate_probes(
    ds: RefDataset,
    probes: Iterable[Probe],
    proposals: tuple[str, ...] = PROPOSAL_SOURCES,
    grounder: Grounder | None = None,
    weights: Path = DEFAULT_WEIGHTS,
    families: tuple[str, ...] = (),
    depth: bool = True,
    combine: str | None = None,
    progress: bool = False,
) -> ProbeReport:
    """Ground every probe on its image of `ds` with each proposal source (`query` with the
    grounder's combine or `combine`, "nothing fits" on) and tally by family; `families` gives
    the order the families are listed in (the others follow in the order they first occur);
    `depth` False grounds from RGB alone."""
    bad = [p for p in proposals if p not in PROPOSAL_SOURCES] or not proposals
    if bad:
        raise GroundingError(
            f"proposals must be among {', '.join(PROPOSAL_SOURCES)}, got {proposals}."
        )
    by_image: dict[int, list[Probe]] = defaultdict(list)
    for probe in probes:
        if probe.image_id not in ds.images:
            raise GroundingError(
                f"probe {probe.text!r} names image {probe.image_id}, not in {ds.root}."
            )
        by_image[probe.image_id].append(probe)
    if not by_image:
        raise GroundingError(f"no expressions to evaluate on {ds.root}.")
    every = [p for image_id in sorted(by_image) for p in by_image[image_id]]
    seen = list(dict.fromkeys([*(f for f in families if any(p.family == f for p in every)),
                               *(p.family for p in every)]))  # fmt: skip
    absent = {p.family for p in every if p.truth is None}
    report = ProbeReport(
        str(ds.root),
        list(proposals),
        [f for f in seen if f not in absent],
        [f for f in seen if f in absent],
    )
    grounder = grounder or Grounder(build_models(weights))
    gt_boxes = _gt_by_image(ds)
    for image_id in tqdm(sorted(by_image), desc="eval", unit="image", disable=not progress):
        frame = frame_of(ds.images[image_id], depth)
        for source in proposals:
            grounder.load(frame, gt_boxes[image_id] if source == "gt" else None)
            for probe in by_image[image_id]:
                _tally_probe(report, source, probe, grounder.query(probe.text, combine=combine))
        report.images += 1
    return report


def _tally_probe(report: ProbeReport, source: str, probe: Probe, result: Any) -> None:
    key = f"{probe.family}|{source}"
    nulled = result.target is None
    report.null[key].add(nulled)
    first = result.candidates[0].box if result.candidates else None
    right = (
        probe.truth is not None and first is not None and _hit(np.asarray(first), list(probe.truth))
    )
    fit = getattr(result, "fit", None)
    if fit is not None:
        report.scored[source].append((float(fit.score), right))
        report.scored[key].append((float(fit.score), right))
    if probe.excluded:
        chosen = result.target.box if result.target is not None else None
        report.excluded_answer[source].add(
            chosen is not None and any(_hit(np.asarray(chosen), list(b)) for b in probe.excluded)
        )
    if probe.read_as:
        read = getattr(result, "read_as", {})
        report.read_right[source].add(all(read.get(t) == m for t, m in probe.read_as))
    if probe.truth is None:
        return
    report.prec[key].add(right and not nulled)
    report.ranked[key].add(right)
    if right:
        report.correct_nulled[source].add(nulled)


def format_probe_table(report: ProbeReport, title: str = "Probes") -> str:
    """The report as text: per family Prec@1, null and ranked-first rates per proposal source,
    the overall rows, the absent families' null rates, correct answers nulled and the ECE."""
    names = {"gt": "GT", "segment": "segmented"}
    cols = report.proposals
    width = 30 + 30 * len(cols)
    head = "".join(f"{names[p] + ': Prec@1':>16}{'null':>7}{'first':>7}" for p in cols)
    lines = [
        f"{title}: {report.data}, {report.images} images; Prec@1 (%) = target IoU > {MIN_IOU} "
        "(null = miss), null = 'nothing fits', first = candidates[0] right",
        "-" * width,
        f"{'family':22}{'n':>8}{head}",
    ]

    def row(label: str, n: int, tallies: list[tuple[Tally, Tally, Tally]]) -> str:
        cells = "".join(
            f"{_pct(prec):>16}{_pct(null):>7}{_pct(first):>7}" for prec, null, first in tallies
        )
        return f"{label:22}{n:>8}{cells}"

    for f in report.families:
        keys = [f"{f}|{p}" for p in cols]
        tallies = [(report.prec[k], report.null[k], report.ranked[k]) for k in keys]
        lines.append(row(f, report.prec[keys[0]].total, tallies))
    overall = [
        (report.overall(report.prec, p), report.overall(report.null, p),
         report.overall(report.ranked, p))
        for p in cols
    ]  # fmt: skip
    lines += ["-" * width, row("all present", overall[0][0].total, overall), ""]
    if report.absent_families:
        lines.append("Absent (naming nothing in the image): the null column is the rate to judge")
        for f in report.absent_families:
            tallies = [(Tally(), report.null[f"{f}|{p}"], Tally()) for p in cols]
            lines.append(row(f, report.null[f"{f}|{cols[0]}"].total, tallies))
    nulled = ", ".join(
        f"{names[p]} {_pct(report.correct_nulled[p]).strip()} % of {report.correct_nulled[p].total}"
        for p in cols
    )
    lines.append(f"Correctly ranked answers nulled: {nulled}")
    for label, table in (("Excluded object as the answer", report.excluded_answer),
                         ("Typos read as meant", report.read_right)):  # fmt: skip
        if any(table[p].total for p in cols):
            cells = ", ".join(
                f"{names[p]} {_pct(table[p]).strip()} % of {table[p].total}" for p in cols
            )
            lines.append(f"{label}: {cells}")
    eces = [report.ece(p) for p in cols]
    if all(e is None for e in eces):
        lines.append(f"ECE of fit.score ({ECE_BINS} bins): not yet (results carry no `fit`)")
    else:
        cells = ", ".join(
            f"{names[p]} {e:.3f}" for p, e in zip(cols, eces, strict=True) if e is not None
        )
        lines.append(f"ECE of fit.score ({ECE_BINS} bins, vs. candidates[0] right): {cells}")
        for f in report.families:
            per = [report.ece(f"{f}|{p}") for p in cols]
            if f in ("typo", "negation") and all(e is not None for e in per):
                cells = ", ".join(f"{names[p]} {e:.3f}" for p, e in zip(cols, per, strict=True))
                lines.append(f"  ECE on {f}: {cells}")
    return "\n".join(lines)
