"""Prec@1, the null rate and calibration (ECE) of the pipeline on probes: any (image, sentence,
truth, family) records, such as the held-out re-wordings of `refground eval --phrasings heldout`."""

from __future__ import annotations

import math
from collections import defaultdict
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

from grounding.build import build_models
from grounding.config import DEFAULT_WEIGHTS
from grounding.data import RefDataset
from grounding.errors import GroundingError
from grounding.evaluate import (
    MIN_IOU,
    PROPOSAL_SOURCES,
    FrameSource,
    Tally,
    gt_by_image,
    is_hit,
    new_tallies,
    pct,
)
from grounding.grounder import Grounder

ECE_BINS = 10  # expected calibration error over ten equal-width bins of score


# The families read by rule layers over the networks (issue 30), whose calibration is listed.
ECE_FAMILIES = ("typo", "negation", "perspective", "support", "support-carrier")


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
    prec: defaultdict[str, Tally] = field(default_factory=new_tallies)
    null: defaultdict[str, Tally] = field(default_factory=new_tallies)
    ranked: defaultdict[str, Tally] = field(default_factory=new_tallies)
    correct_nulled: defaultdict[str, Tally] = field(default_factory=new_tallies)
    excluded_answer: defaultdict[str, Tally] = field(default_factory=new_tallies)
    read_right: defaultdict[str, Tally] = field(default_factory=new_tallies)
    scored: defaultdict[str, list[tuple[float, bool]]] = field(
        default_factory=lambda: defaultdict(list)
    )
    images: int = 0
    sensor: str = ""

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

        out: dict[str, Any] = {
            "data": self.data,
            "images": self.images,
            "sensor": self.sensor or None,
            "proposals": {},
        }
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
    frames: FrameSource | None = None,
) -> ProbeReport:
    """Ground every probe on its image of `ds` (as `frames` reads it; default as stored) with
    each proposal source (`query` with the grounder's combine or `combine`, "nothing fits" on)
    and tally by family; `families` gives the order the families are listed in (the others
    follow in the order they first occur); `depth` False grounds from RGB alone."""
    frames = frames or FrameSource()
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
        sensor=frames.name,
    )
    grounder = grounder or Grounder(build_models(weights))
    gt_boxes = gt_by_image(ds)
    for image_id in tqdm(sorted(by_image), desc="eval", unit="image", disable=not progress):
        frame = frames.read(ds.images[image_id], depth)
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
        probe.truth is not None
        and first is not None
        and is_hit(np.asarray(first), list(probe.truth))
    )
    fit = getattr(result, "fit", None)
    if fit is not None:
        report.scored[source].append((float(fit.score), right))
        report.scored[key].append((float(fit.score), right))
    if probe.excluded:
        chosen = result.target.box if result.target is not None else None
        report.excluded_answer[source].add(
            chosen is not None and any(is_hit(np.asarray(chosen), list(b)) for b in probe.excluded)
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
    width = 30 + 33 * len(cols)
    head = "".join(f"{names[p] + ': Prec@1':>19}{'null':>7}{'first':>7}" for p in cols)
    sensor = f", as sensor {report.sensor} gives them" if report.sensor else ""
    lines = [
        f"{title}: {report.data}, {report.images} images{sensor}; Prec@1 (%) = target IoU > "
        f"{MIN_IOU} (null = miss), null = 'nothing fits', first = candidates[0] right",
        "-" * width,
        f"{'family':22}{'n':>8}{head}",
    ]

    def row(label: str, n: int, tallies: list[tuple[Tally, Tally, Tally]]) -> str:
        cells = "".join(
            f"{pct(prec):>19}{pct(null):>7}{pct(first):>7}" for prec, null, first in tallies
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
        f"{names[p]} {pct(report.correct_nulled[p]).strip()} % of {report.correct_nulled[p].total}"
        for p in cols
    )
    lines.append(f"Correctly ranked answers nulled: {nulled}")
    for label, table in (("Excluded object as the answer", report.excluded_answer),
                         ("Typos read as meant", report.read_right)):  # fmt: skip
        if any(table[p].total for p in cols):
            cells = ", ".join(
                f"{names[p]} {pct(table[p]).strip()} % of {table[p].total}" for p in cols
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
            if f in ECE_FAMILIES and all(e is not None for e in per):
                cells = ", ".join(f"{names[p]} {e:.3f}" for p, e in zip(cols, per, strict=True))
                lines.append(f"  ECE on {f}: {cells}")
    return "\n".join(lines)
