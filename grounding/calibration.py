"""Tuning and calibration of the pipeline on a data set's val split: the relevancy clustering's
grid search (`tune_clustering`), and the "nothing fits" floors and the fit score's logistic
model (`calibrate`), which `refground eval --calibrate --proposals gt` writes into the config."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from sklearn.linear_model import LogisticRegression
from tqdm import tqdm

from grounding.clustering import ANCHORS, ClusterConfig
from grounding.data import RefDataset
from grounding.errors import GroundingError
from grounding.evaluate import PROPOSAL_SOURCES, frame_of, gt_by_image, is_hit
from grounding.fit import FEATURES, Answer, FitScore, NothingFits, Support
from grounding.grounder import Grounder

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
    gt_boxes = gt_by_image(ds)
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
                        hits[v] += is_hit(boxes[rel[int(np.argmax(key))]], truth)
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
    right = truth is not None and is_hit(grounder.scene.boxes[a.relevant[best]], truth)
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
    gt_boxes = gt_by_image(ds)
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
