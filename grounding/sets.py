"""Every object a description fits, for plurals ("all the red blocks", "how many cups").

    members(grounder, "the red block")   # [Candidate, ...] best first, each one a red block

A query's `fit` judges the words against the whole scene (is anything here red, is anything a
block). A set needs that judgement for each object alone: a proposal is a member when the
`NothingFits` floors, applied to what that proposal by itself says of the words
(`Grounder.support` over it alone), leave no word of the thing itself unsupported (a landmark's
words, "the bowl" of "the cups left of the bowl", are the whole scene's, judged by the query's
own `fit`; with a relation, the members are those the ranking keeps: at least RELATED_SHARE of
the best one's share). Typos are read first and words that exclude ("the cups that are not
red") drop the members that bear the exclusion, as `Grounder.query` does. On the development
scenes 0-11 (8 objects) this gave the exact set for 142 of 144 category and colour-category
descriptions.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from grounding.negation import parse_negation
from grounding.result import Candidate
from grounding.text import tokenize

if TYPE_CHECKING:
    from grounding.grounder import Grounder

# A member bearing what the words exclude with at least this probability is dropped.
EXCLUDED_FROM = 0.5
# With a relation to another thing ("the cups left of the bowl"), a member's share of the
# ranking is at least this part of the best member's.
RELATED_SHARE = 0.25


def members(grounder: Grounder, text: str) -> list[Candidate]:
    """The candidates of `grounder.query(text)` that the words fit one by one, in its order."""
    result = grounder.query(text)
    if not result.fit.ok:
        return []  # a landmark or a word nothing in view bears ("the cups left of the vase")
    reading = grounder.read(result.query)
    negation = parse_negation(reading.text)
    said = negation.positive if negation is not None else reading.text
    tokens, active, _, _ = grounder.stage1(said)
    phrases = grounder.described_phrases(tokens)
    own = _target_words(grounder, said, tokens, phrases)
    floors = grounder.cfg.nothing_fits
    fits = set()
    for i in active:
        missing = floors.unsupported(grounder.support(said, tokens, np.array([i]), phrases[:1]))
        if not own & set(missing):
            fits.add(int(i))
    if negation is not None and fits:
        kept = np.array(sorted(fits))
        bearing = grounder.excluded(negation, kept)
        fits = {int(i) for i, p in zip(kept, bearing, strict=True) if p < EXCLUDED_FROM}
    found = [c for c in result.candidates if c.index in fits]
    if len(phrases) > 1 and found:  # a relation to another thing: the ones the ranking keeps
        best = max(c.score for c in found)
        found = [c for c in found if c.score >= RELATED_SHARE * best]
    return found


def _target_words(
    grounder: Grounder, said: str, tokens: list[int], phrases: list[list[int]]
) -> set[str]:
    """The words of the query's first described phrase, the thing itself ("red", "block" of
    "the red block left of the bowl"): those are judged on each object; a landmark's words
    are the whole scene's to bear (the query's own fit)."""
    if not phrases:
        return set()
    caption_map = grounder.models.captioner.caption_map
    first = set(phrases[0])
    return {w for w, t in zip(tokenize(said), tokens, strict=False) if int(caption_map[t]) in first}
