"""What a query answers: ranked candidates, the target and its fit, as CONTRACT.md's JSON."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class Fit:
    """Whether the expression names something in view (ok), the calibrated probability that
    the answer is right (score), and the words nothing in the scene supports."""

    ok: bool
    score: float
    unsupported: list[str]

    def to_json(self) -> dict[str, Any]:
        return {
            "ok": self.ok,
            "score": round(float(self.score), 4),
            "unsupported": self.unsupported,
        }


def place_json(
    box: Sequence[float], centroid: Sequence[float] | None
) -> dict[str, list[float] | None]:
    """{"box", "centroid"} as CONTRACT.md's JSON writes them: pixels to 0.01, metres to 0.1 mm."""
    return {
        "box": [round(float(v), 2) for v in box],
        "centroid": None if centroid is None else [round(float(v), 4) for v in centroid],
    }


@dataclass(frozen=True)
class Candidate:
    """One proposal as the answer lists it. box: XYXY pixels; centroid: world metres or None;
    score: for relevant candidates their share of the ranking (`rank_shares`: a softmax of
    the rank keys, so the list is sorted by it and the shares sum to 1), 0 for the others,
    which relevancy clustering left out (and for excluded ones); caption: stage 1's words;
    index: its proposal's index in the loaded scene (what `Grounder.ask` takes); extent:
    (dx, dy, dz) metres of its points' box (`Proposal.extent`), None without depth.
    How sure the answer is: `GroundingResult.fit.score`, calibrated."""

    box: tuple[float, float, float, float]
    centroid: tuple[float, float, float] | None
    score: float
    caption: str
    relevant: bool
    index: int
    extent: tuple[float, float, float] | None = None

    def to_json(self) -> dict[str, Any]:
        return {
            **place_json(self.box, self.centroid),
            "score": float(self.score),
            "caption": self.caption,
            "relevant": bool(self.relevant),
        }


@dataclass(frozen=True)
class GroundingResult:
    """The answer to one query: every proposal ranked best first; target = candidates[0], or
    None when nothing in the scene fits. timing_ms: {"load", "query"} milliseconds. read_as:
    each query word read as another (a typo: {"bkue": "blue"}, `grounding.spelling`);
    ambiguous: of those, the ones with other readings about as near that other objects bear
    (the reading used first), which the dialogue asks about ("Did you mean the blue block?").
    capped: the sentence perception gave when its work on the frame reached a cap (which cap,
    and how far it got), else None; in the JSON it is timing_ms["capped"], there only then."""

    query: str
    target: Candidate | None
    candidates: list[Candidate]
    timing_ms: dict[str, float]
    fit: Fit = field(default_factory=lambda: Fit(False, 0.0, []))
    read_as: dict[str, str] = field(default_factory=dict)
    ambiguous: dict[str, tuple[str, ...]] = field(default_factory=dict)
    capped: str | None = None

    def to_json(self) -> dict[str, Any]:
        """The `refground ground --json` object of CONTRACT.md."""
        target = None
        if self.target is not None:
            target = self.target.to_json()
            del target["relevant"]
        return {
            "query": self.query,
            "target": target,
            "candidates": [c.to_json() for c in self.candidates],
            "fit": self.fit.to_json(),
            "read_as": dict(self.read_as),
            "timing_ms": {
                **{k: round(float(v), 2) for k, v in self.timing_ms.items()},
                **({"capped": self.capped} if self.capped else {}),
            },
        }
