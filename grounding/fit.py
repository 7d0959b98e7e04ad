"""Whether a query names something in view, and how sure its answer is (CONTRACT.md's `fit`).

    missing = NothingFits().unsupported(analysis.support)   # the words nothing in view bears
    score = FitScore()(analysis.support.features(answer))   # P(the answer is right)

Judged on the scene, never on how probable the wording is (DESIGN.md, "Language").
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import astuple, dataclass

import numpy as np

from grounding.errors import GroundingError
from grounding.text import NOUN_WORDS


@dataclass(frozen=True)
class NothingFits:
    """Floors on what the scene says of a query's words, below which a word names nothing in
    view: its evidence (Captioner.word_evidence: its best log p on a region where a
    description would say it, minus its log p over regions in general, nats) and its place in
    its phrase (Captioner.phrase_gaps: log p on the phrase's best region against its best on
    any region, nats). Judged on the scene, not on the wording: how probable a sentence is
    plays no part. Calibrated on the val split of the evaluation set by
    `grounding.calibration.calibrate` (`refground eval --calibrate --proposals gt`); the defaults
    are the shipped weights' values. `min_noun` is a floor of its own on the evidence of the
    category nouns the query names ("mug", "glass"), for weights whose kindred categories (a
    glass for "the mug") lend a missing noun more evidence than a missing colour gets;
    calibration decides whether it binds (for the shipped weights it does: it lies above
    `min_evidence`)."""

    min_evidence: float = -0.6687
    min_phrase: float = -3.6702
    min_noun: float = 0.7715

    def __post_init__(self) -> None:
        if any(math.isnan(v) for v in astuple(self)):
            raise GroundingError("NothingFits floors must be numbers (inf disables one).")

    @classmethod
    def open(cls) -> NothingFits:
        """Floors that null nothing (what calibration starts from)."""
        return cls(-math.inf, -math.inf, -math.inf)

    def unsupported(self, support: Support) -> list[str]:
        """The words of a query nothing in the scene bears: below a floor, unknown things,
        what it names when nothing is in view, or every word of a query that names nothing."""
        if support.empty:
            return list(support.unknown) or list(support.words)
        low = [w for w, v in zip(support.evidence_words, support.evidence, strict=True)
               if v < self.min_evidence]  # fmt: skip
        low += [w for w, v in support.noun_evidence() if v < self.min_noun]
        low += [w for w, v in zip(support.phrase_words, support.phrase_gaps, strict=True)
                if v < self.min_phrase]  # fmt: skip
        return list(dict.fromkeys([*support.unknown, *support.absent, *low]))


@dataclass(frozen=True)
class FitScore:
    """The calibrated probability that an answer is right, a logistic regression over
    `Support.features` (fitted by `grounding.calibration.calibrate` on the val split of the
    evaluation set, right answers against wrong ones and absent things)."""

    weights: tuple[float, ...] = (0.4646, 0.6118, 0.0000, 0.3738, -0.1309, 0.4436)
    bias: float = 1.9176

    def __post_init__(self) -> None:
        if len(self.weights) != len(FEATURES):
            raise GroundingError(f"FitScore needs {len(FEATURES)} weights ({', '.join(FEATURES)}).")

    def __call__(self, features: Sequence[float]) -> float:
        z = self.bias + sum(w * x for w, x in zip(self.weights, features, strict=True))
        return 1.0 / (1.0 + math.exp(-max(-50.0, min(50.0, z))))


# What FitScore reads, each clipped to a range where it still tells something: the support
# of the query's words, and of the answer its combined probability, its stage-1 loss as the
# target (Analysis.target_losses) and its lead in rank key over the runner-up.
FEATURES = ("evidence", "phrase", "unknown", "top_logprob", "target_loss", "margin")
_CLIP = {
    "evidence": (-15.0, 5.0),
    "phrase": (-15.0, 0.0),
    "top_logprob": (-15.0, 0.0),
    "target_loss": (0.0, 10.0),
    "margin": (0.0, 10.0),
}


@dataclass(frozen=True)
class Answer:
    """What FitScore reads of the first-ranked candidate: its combined probability (prob),
    its stage-1 loss as the target (nats) and its rank key's lead over the runner-up (inf
    when it has none)."""

    prob: float
    target_loss: float = 0.0
    margin: float = math.inf

    @classmethod
    def of(cls, target_losses: np.ndarray, key: np.ndarray, prob: np.ndarray) -> Answer:
        """The first-ranked of the relevant candidates (rank keys `key`, probabilities `prob`,
        stage-1 losses as the target `target_losses`, all (R,))."""
        best = int(np.argmax(key))
        rest = np.delete(key, best)
        margin = float(key[best] - rest.max()) if len(rest) else math.inf
        losses = target_losses
        loss = float(losses[best]) if len(losses) == len(key) else 0.0
        return cls(float(prob[best]), loss, margin)


@dataclass(frozen=True)
class Support:
    """What the scene says of each word a query names, for `fit` (all over the active
    proposals): words: every word as written; evidence (W,) per caption word (their user
    words in evidence_words); phrase_gaps per word of each caption phrase (phrase_words);
    unknown: names of things we have no word for; absent: with no proposal in the scene, what
    the query names (the words of its described phrases: nothing in view bears them); empty: the
    query names nothing at all (fillers, unknown words, another language)."""

    words: tuple[str, ...]
    evidence_words: tuple[str, ...] = ()
    evidence: tuple[float, ...] = ()
    phrase_words: tuple[str, ...] = ()
    phrase_gaps: tuple[float, ...] = ()
    unknown: tuple[str, ...] = ()
    absent: tuple[str, ...] = ()
    empty: bool = False

    def noun_evidence(self) -> list[tuple[str, float]]:
        """(word, evidence) of the category nouns among the caption words (for `min_noun`)."""
        pairs = zip(self.evidence_words, self.evidence, strict=True)
        return [(w, v) for w, v in pairs if w in NOUN_WORDS]

    def features(self, answer: Answer) -> tuple[float, ...]:
        """FitScore's inputs (FEATURES) for an answer to the query."""
        raw = {
            "evidence": min(self.evidence, default=0.0),
            "phrase": min(self.phrase_gaps, default=0.0),
            "unknown": float(bool(self.unknown) or self.empty),
            "top_logprob": math.log(max(answer.prob, 1e-12)),
            "target_loss": answer.target_loss,
            "margin": answer.margin,
        }
        return tuple(float(np.clip(raw[k], *_CLIP.get(k, (-np.inf, np.inf)))) for k in FEATURES)
