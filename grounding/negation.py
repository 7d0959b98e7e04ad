"""Negation and exclusion (issue 30): "the bottle that is not yellow", "the non-red cup", "any box
except the gray one", "not the pink box, the other one", "the box that is neither yellow nor
white", "the purple thing that is not a ball", "other than", "but not", "any X but the C one".

    negation = parse_negation("the bottle that is not yellow")
    negation.positive, negation.colours          # "the bottle", ("yellow",)
    p = bears(models.captioner, vocab, scene.next_words[idx], negation)   # per region

A rule layer over the networks, which were never trained on such words: the positive part is
grounded as a query of its own, and each candidate is judged on whether it bears what the words
exclude, by the captioner's word evidence on it (the same per-word evidence "nothing fits" reads,
`Captioner.word_evidence`, per region here): its share of a colour among the colours
(of a category among the categories), so that a region bears "yellow" when yellow is what stage
1 would say of it rather than another colour. Those that bear the exclusion go after the others;
how sure the answer is falls by the doubt that it bears it. Only exclusions of colours and
categories are read so: one that names a side, a place or a size ("not far from the bowl", "the
cup on the left, not the right one", "the big bowl, not the small one") is left to the networks,
which learnt those contrasts from the training wording.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from grounding.text import CATEGORY_NAMES, CLAUSE_BREAK, Vocab, tokenize

COLOUR_WORDS = (
    "red", "orange", "yellow", "green", "blue", "purple", "pink", "white", "black", "gray", "grey",
)  # fmt: skip
# Each category's names (its kin: training draws among them at random).
CATEGORY_WORDS = {name: cat for cat, names in CATEGORY_NAMES.items() for name in names}
_BREAK = ","
# Cues of an exclusion, each a run of tokens; what follows it to the clause's end is excluded.
CUES = (
    ("other", "than"), ("but", "not"), ("apart", "from"), ("isn", "t"), ("aren", "t"),
    ("but", "the"), ("not",), ("isnt",), ("arent",), ("except",), ("excluding",),
    ("neither",),
)  # fmt: skip
# Words that lead into a relative clause before its cue ("that is not", "which isn't").
LEADS = frozenset(("that", "which", "is", "s", "are", "who", "and", "but"))
# Words in an excluded span that make it a contrast the networks read themselves.
CONTRASTS = frozenset((
    "left", "right", "front", "back", "behind", "near", "far", "close", "closer", "nearer",
    "farther", "further", "middle", "leftmost", "rightmost", "small", "big", "large", "little",
    "tiny", "huge", "bigger", "smaller", "larger", "first", "second", "third", "fourth", "fifth",
    "from", "to", "of", "next", "beside", "between", "side", "top", "bottom", "nearest",
    "farthest", "closest", "biggest", "smallest", "tall", "taller", "short", "shorter",
))  # fmt: skip
# "the other one", "the one else": the thing the positive part names.
OTHER_WORDS = frozenset(("other", "else", "instead"))
# The excluded share above which a candidate counts as bearing the exclusion.
BEARS = 0.5
# What a candidate that bears the exclusion loses in rank key (nats: far more than any lead).
EXCLUDED_PENALTY = 1000.0


@dataclass(frozen=True)
class Negation:
    """A query that excludes: `positive` the text to ground (what is left when the exclusion is
    taken out), `colours` / `categories` what the excluded objects are (a candidate bears the
    exclusion when it is of one of the colours, and of one of the categories, each where given)."""

    positive: str
    colours: tuple[str, ...] = ()
    categories: tuple[str, ...] = ()


def _tokens(text: str) -> list[str]:
    out: list[str] = []
    for clause in CLAUSE_BREAK.split(text):
        words = tokenize(clause)
        if words:
            out += [*words, _BREAK]
    return out


def category_of(word: str) -> str | None:
    """The category a word names, singular or plural ("cups", "boxes"), else None."""
    for form in (word, word.removesuffix("s"), word.removesuffix("es")):
        if form in CATEGORY_WORDS:
            return CATEGORY_WORDS[form]
    return None


def _cue_at(tokens: list[str], i: int) -> int:
    """The length of the cue starting at tokens[i], 0 when none does."""
    for cue in CUES:
        if tuple(tokens[i : i + len(cue)]) == cue:
            return len(cue)
    return 0


def parse_negation(text: str) -> Negation | None:
    """The query's exclusion (`Negation`), or None when it excludes nothing, or nothing but a
    side, place or size (`CONTRASTS`), which the networks read themselves."""
    tokens = _tokens(text)
    for i, word in enumerate(tokens):
        if word == "non" and i + 1 < len(tokens) and tokens[i + 1] in COLOUR_WORDS:
            positive = tokens[:i] + tokens[i + 2 :]
            colour = tokens[i + 1]
            return _negation(positive, ["gray" if colour == "grey" else colour], [])
        n = _cue_at(tokens, i)
        if not n:
            continue
        end = tokens.index(_BREAK, i)
        span = tokens[i + n : end]
        if not span or set(span) & CONTRASTS:
            return None
        colours = ["gray" if w == "grey" else w for w in span if w in COLOUR_WORDS]
        categories = [c for w in span if (c := category_of(w)) is not None]
        if not colours and not categories:
            return None
        before = tokens[:i]
        while before and before[-1] in (*LEADS, _BREAK):
            before.pop()
        after = [w for w in tokens[end:] if w not in OTHER_WORDS]
        positive = before + after
        named = any(category_of(w) for w in positive) or any(w in COLOUR_WORDS for w in positive)
        if not named and categories:
            # "not the pink box, the other one": the other box.
            positive = [w for w in positive if w not in ("one", "ones")] or ["the"]
            positive += [categories[0] if len(set(categories)) == 1 else "thing"]
            if len(set(categories)) == 1:
                categories = []
        return _negation(positive, colours, categories)
    return None


def _negation(positive: list[str], colours: list[str], categories: list[str]) -> Negation | None:
    words = [w for w in positive if w != _BREAK]
    if not any(w.isalnum() for w in words):
        return None
    return Negation(
        " ".join(words), tuple(dict.fromkeys(colours)), tuple(dict.fromkeys(categories))
    )


def _share(evidence: torch.Tensor, groups: list[list[int]], chosen: list[int]) -> torch.Tensor:
    """(A,) per region the softmax share of the `chosen` groups among the region's two likeliest
    of `groups` of word ids, each group scored by its best word's evidence (A, V): of the two
    colours it looks most like, how much is the excluded one (a dark red bottle the captioner
    finds about as gray as red is red, and "the bottle that is not red" is not it)."""
    scores = torch.stack([evidence[:, g].amax(dim=1) for g in groups], dim=1)  # (A, G)
    second = scores.topk(min(2, scores.shape[1]), dim=1).values[:, -1:]
    scores = scores.masked_fill(scores < second, float("-inf"))
    return torch.softmax(scores, dim=1)[:, chosen].sum(dim=1)


def bears(
    word_prior: torch.Tensor, vocab: Vocab, next_words: torch.Tensor, negation: Negation
) -> torch.Tensor:
    """(A,) for each region the probability that it bears what `negation` excludes, from its
    `next_words` (A, T, V) (`Captioner.next_word_logprobs`) less the word prior: its share of the
    excluded colours among the colours times that of the excluded categories among ours."""
    evidence = next_words.amax(dim=1) - word_prior  # (A, V)
    p = torch.ones(len(next_words))
    for said, groups_of in ((negation.colours, _colour_groups), (negation.categories, _groups)):
        if not said:
            continue
        names, groups = groups_of(vocab)
        chosen = [names.index(n) for n in dict.fromkeys(said) if n in names]
        if chosen:
            p = p * _share(evidence, groups, chosen)
    return p


def _colour_groups(vocab: Vocab) -> tuple[list[str], list[list[int]]]:
    names = [c for c in COLOUR_WORDS if c != "grey"]
    kin = {"gray": ("gray", "grey")}
    groups = [[vocab.word_id(w) for w in kin.get(c, (c,)) if w in vocab] for c in names]
    return names, groups


def _groups(vocab: Vocab) -> tuple[list[str], list[list[int]]]:
    names = list(CATEGORY_NAMES)
    groups = [
        [vocab.word_id(n.split()[-1]) for n in CATEGORY_NAMES[c] if n.split()[-1] in vocab]
        for c in names
    ]
    return names, groups


def score_down(key: np.ndarray, bearing: np.ndarray) -> tuple[np.ndarray, float, bool]:
    """(rank keys, how sure the answer is not excluded, whether any candidate is left) for the
    relevant candidates' `key` (R,) and their probabilities of bearing the exclusion `bearing`
    (R,): those that bear it (over BEARS) go after the others, in their order."""
    bears_it = bearing > BEARS
    key = np.where(bears_it, key - EXCLUDED_PENALTY, key)
    best = int(np.argmax(key))
    return key, float(1.0 - bearing[best]), not bool(bears_it.all())
