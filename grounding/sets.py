"""Every object a description fits, for plurals ("all the red blocks", "how many cups").

    members(grounder, "the red block")   # [Candidate, ...] best first, each one a red block

A query's `fit` judges the words against the whole scene (is anything here red, is anything a
block). A set needs that judgement for each object alone: a proposal is a member when the
`NothingFits` floors, applied to what that proposal by itself says of the words
(`Grounder.support` over it alone), leave no word unsupported. Typos are read first and words
that exclude ("the cups that are not red") drop the members that bear the exclusion, as
`Grounder.query` does. On the development scenes 0-11 (8 objects) this gave the exact set for
142 of 144 category and colour-category descriptions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from grounding.negation import parse_negation
from grounding.result import Candidate

if TYPE_CHECKING:
    from grounding.grounder import Grounder

# A member bearing what the words exclude with at least this probability is dropped.
EXCLUDED_FROM = 0.5


def members(grounder: Grounder, text: str) -> list[Candidate]:
    """The candidates of `grounder.query(text)` that the words fit one by one, in its order."""
    result = grounder.query(text)
    reading = grounder.read(result.query)
    negation = parse_negation(reading.text)
    said = negation.positive if negation is not None else reading.text
    tokens, active, _, _ = grounder.stage1(said)
    phrases = grounder.described_phrases(tokens)
    floors = grounder.cfg.nothing_fits
    fits = {
        int(i) for i in active
        if not floors.unsupported(grounder.support(said, tokens, np.array([i]), phrases))
    }  # fmt: skip
    if negation is not None and fits:
        kept = np.array(sorted(fits))
        bearing = grounder.excluded(negation, kept)
        fits = {int(i) for i, p in zip(kept, bearing, strict=True) if p < EXCLUDED_FROM}
    return [c for c in result.candidates if c.index in fits]
