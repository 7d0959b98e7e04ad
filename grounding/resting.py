"""Support relations (issue 30): what lies in or on what. "the cup in the bowl", "the block on
the plate", "the ball that is in a cup", "the can on top of the box", "the block off the plate",
"the plate with the mug on it", "the bowl holding the ball", "the box under the can".

    rest = parse_resting("the plate with the mug on it")
    rest.target, rest.landmark, rest.carried         # "the plate", "the mug", False
    held = resting_on(proposals, xs, ys)             # (X, Y) bool: x lies in or on y

A rule layer over the networks (trained on scenes with stacks, but with no "in" / "on" words):
the target's words and the landmark's are read by stage 1 over every proposal in view (an object
in a bowl is often captioned as something else, so the target words' relevant cluster is not
enough), and the answer is the proposal likeliest to be what the target words name *and* to lie
in or on what the landmark words name (or, "with the mug on it", to carry it), where the
landmark words name the carrier better than what lies in it (a bowl's crop shows the can in
it). Whether one lies in or on another is read from the depth: its centre over the other's
footprint (its oriented box on the table, with RIM_M to spare), or, when it is raised, the
other's centre under its own footprint (a bowl on a can hides the can's top, so the can is seen
as a sliver in front); and either its base (the lowest of its points that are not the other's:
a box given for a bowl on a can holds the can) more than BASE_M above the other's, or its
footprint smaller than the other's by SIZE_M (a cup in a bowl stands on the bowl's floor, about
as low as the bowl) while the other's base is not above its own (nothing lies in what stands on
it). When none does, nothing fits, and `fit.unsupported` holds the relation's words ("on the
green plate"). "in" and "on" are one relation here: people say "the ball on the bowl" and "the
block in the box" too.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from grounding.fit import Answer
from grounding.negation import COLOUR_WORDS, category_of
from grounding.perception import Proposal
from grounding.ranking import NAMED_NATS, predicted_tokens
from grounding.text import tokenize

if TYPE_CHECKING:
    from grounding.grounder import Analysis, Grounder

RIM_M = 0.01  # m: a centre this far beyond the other's footprint still lies over it
BASE_M = 0.01  # m: its base above the other's by more than this
SIZE_M = 0.01  # m: or its footprint's longer side shorter than the other's by more than this
# Shares counted: a landmark's within NAMED_NATS of the best one's, a target's within TARGET_NATS
# (wider: what lies in a bowl is often captioned as something else).
TARGET_NATS = 4.6
UNSUPPORTED_PENALTY = 1000.0  # rank key a candidate that lies in or on no landmark loses
# Cues of "X lies in / on Y", longest first, and of "Y carries X" (with what must follow X).
_ON = (("on", "top", "of"), ("out", "of"), ("inside", "of"), ("in",), ("inside",), ("into",),
       ("on",), ("onto",), ("off",), ("atop",))  # fmt: skip
_CARRY = (("that", "has"), ("which", "has"), ("that", "holds"), ("with",), ("holding",),
          ("containing",), ("carrying",), ("supporting",), ("under",), ("underneath",),
          ("beneath",))  # fmt: skip
_NEEDS_IT = frozenset((("with",), ("that", "has"), ("which", "has")))  # "... with a mug on it"
_IT = frozenset(("it", "them", "top"))
_DETERMINERS = frozenset(("the", "a", "an", "that", "this", "some", "any", "one"))
_SIZES = frozenset(("small", "big", "large", "little", "tiny", "huge", "medium", "tall", "short"))
_MODIFIERS = _DETERMINERS | _SIZES | frozenset(COLOUR_WORDS)
_GENERIC = frozenset(("thing", "object", "item", "one"))
# Words that lead into the relation ("the cup that is sitting in the bowl").
_LEADS = frozenset((
    "that", "which", "is", "s", "are", "sitting", "resting", "lying", "standing", "placed", "put",
    "set", "kept", "now", "right", "just",
))  # fmt: skip


@dataclass(frozen=True)
class RestingScore:
    """`fit.score` of a query read through "in" / "on", as often right as such answers were on
    the development set of stacks (seed 1002, 40 scenes of `sim.dataset.stacked`, never the
    evaluation set's seed 1003; ground-truth and segmented proposals pooled; the weights and
    this module's rules of stop 41), by Laplace's rule of succession. An answer found lying in
    or on what the landmark words name: right in 152 of 152 queries naming something there
    (an answer to one naming nothing there, 6 of 144, is the nothing-fits rate's to count, as
    calibration is judged per family of queries naming something there: pooled, 152 of 158
    gave 0.962 and an ECE of 0.057 on those families). When nothing lies in or on it, the
    first candidate was still the one meant in 4 of 144 queries, both kinds pooled (a query
    naming nothing has no right first candidate). Neither the rank share, its margin nor the
    caption loss told right answers from wrong there (AUC 0.38-0.49), so each outcome has one
    score; the logistic FitScore, fitted on queries without the relation, gave these 0.99."""

    answered: float = 0.994
    lost: float = 0.034


@dataclass(frozen=True)
class Resting:
    """A query that names what lies in or on what: `target` the text of what is meant,
    `landmark` that of the other, `carried` True when the target lies in or on the landmark
    ("the cup in the bowl"), False when the landmark lies in or on it ("the bowl with the cup in
    it"); `phrase` the relation's words, for `fit.unsupported`."""

    target: str
    landmark: str
    carried: bool
    phrase: str


def _noun_phrase(tokens: list[str], i: int) -> int:
    """The length of a plain noun phrase naming one of our categories at tokens[i] ("the green
    plate", "a small cup"), 0 when there is none (no category, or another word on the way:
    "the left of", "front", "the middle")."""
    j = i
    while j < len(tokens) and tokens[j] in _MODIFIERS:
        j += 1
    if j < len(tokens) and tokens[j] in ("coffee", "soda", "water", "tin", "toy", "cardboard"):
        j += 1
    return j + 1 - i if j < len(tokens) and category_of(tokens[j]) is not None else 0


def _cue(tokens: list[str], i: int, cues: Sequence[tuple[str, ...]]) -> tuple[str, ...] | None:
    for cue in cues:
        if tuple(tokens[i : i + len(cue)]) == cue:
            return cue
    return None


def _head_before(words: list[str]) -> bool:
    return any(category_of(w) is not None or w in _GENERIC for w in words)


def parse_resting(text: str) -> Resting | None:
    """The query's support relation (`Resting`), or None when it names none (a side, a place or
    another relation: "on the left of the bowl", "in front of the cup", "in the middle")."""
    tokens = tokenize(text)
    for i in range(1, len(tokens)):
        on = _cue(tokens, i, _ON)
        if on is not None:
            n = _noun_phrase(tokens, i + len(on))
            before = tokens[:i]
            while before and before[-1] in _LEADS:
                before.pop()
            if n and _head_before(before):
                end = i + len(on) + n
                named = " ".join(tokens[i + len(on) : end])
                phrase = " ".join(tokens[i:end])
                return Resting(" ".join(before + tokens[end:]), named, True, phrase)
        carry = _cue(tokens, i, _CARRY)
        if carry is not None:
            start = i + len(carry)
            n = _noun_phrase(tokens, start)
            end = start + n
            if not n or not _head_before(tokens[:i]):
                continue
            tail = tokens[end : end + 3]
            on_it = _cue(tail, 0, _ON)
            if carry in _NEEDS_IT:
                if on_it is None or not (
                    set(tail[len(on_it) : len(on_it) + 1]) & _IT
                    or on_it == ("on", "top", "of")
                    or tail[:1] == ["inside"]
                ):
                    continue
                k = len(on_it)
                end += k + (1 if tail[k : k + 1] and tail[k] in _IT else 0)
            phrase = " ".join(tokens[i:end])
            before = tokens[:i]
            while before and before[-1] in _LEADS:
                before.pop()
            landmark = " ".join(tokens[start : start + n])
            return Resting(" ".join(before + tokens[end:]), landmark, False, phrase)
    return None


def resting_on(proposals: Sequence[Proposal], xs: Sequence[int], ys: Sequence[int]) -> np.ndarray:
    """(X, Y) bool: whether proposal xs[a] lies in or on proposal ys[b] (its centre over the
    other's footprint, or the other's centre under its own while its base is higher; and its
    base higher by BASE_M, or its footprint smaller by SIZE_M while the other's base is not
    higher than its own); False where either has no depth. Its base is that of its points that
    are not the other's: a box given for a bowl on a can holds the can below it
    (`Proposal.base_without`)."""
    out = np.zeros((len(xs), len(ys)), bool)
    for a, i in enumerate(xs):
        x = proposals[i]
        if x.centroid is None or x.base is None:
            continue
        for b, j in enumerate(ys):
            y = proposals[j]
            if i == j or y.centroid is None or y.extent is None or y.base is None:
                continue
            base = x.base_without(y)
            raised = base is not None and base > y.base + BASE_M
            # Smaller, and not under it: nothing lies in what stands on it.
            under = (y.base_without(x) or 0.0) > x.base + BASE_M
            smaller = (
                x.extent is not None
                and max(x.extent[:2]) < max(y.extent[:2]) - SIZE_M
                and not under
            )
            over = _over(x, y) or (raised and _over(y, x))
            out[a, b] = over and (raised or smaller)
    return out


def _over(x: Proposal, y: Proposal) -> bool:
    """Whether x's centre lies over y's footprint (its oriented box on the table, RIM_M to
    spare); False where y has no footprint."""
    if x.centroid is None or y.centroid is None or y.extent is None:
        return False
    c, s = np.cos(-(y.yaw or 0.0)), np.sin(-(y.yaw or 0.0))
    dx, dy = x.centroid[0] - y.centroid[0], x.centroid[1] - y.centroid[1]
    u, v = c * dx - s * dy, s * dx + c * dy
    return bool(abs(u) <= 0.5 * y.extent[0] + RIM_M and abs(v) <= 0.5 * y.extent[1] + RIM_M)


def _shares(losses: np.ndarray) -> np.ndarray:
    """Stage 1's share of each proposal as what the words name: a softmax of its caption loss
    over the whole of the words (nats)."""
    z = -np.asarray(losses, dtype=np.float64)
    z = np.exp(z - z.max())
    return z / z.sum()


def resting(
    grounder: Grounder, rest: Resting, a: Analysis, key: np.ndarray
) -> tuple[np.ndarray, np.ndarray, Answer | None, list[str]]:
    """(candidates, their rank keys, the answer, what is missing) of a query that names what
    lies in or on what, from the target words' analysis `a` (with `key` over its relevant
    candidates). Every proposal in view is weighed, not only those the target words keep: the
    networks never saw one object in another, and an object in a bowl is often captioned as
    something else. A proposal's likelihood is stage 1's share of it as what the target words
    name times the largest share, as what the landmark words name, of one it lies in or on (or
    that lies in or on it, "with the mug on it"); the candidates are those with a likelihood,
    likeliest first. When none has one, or a colour the landmark words name is borne by nothing
    (its kind may be hidden under what lies on it), nothing fits: `a`'s relevant candidates come
    back with `key` pushed down, no answer, and as missing what stage 1 finds unsupported of the
    landmark words (the "nothing fits" floors, as for any query), or else the relation's words."""
    tokens, on_active, on_losses, _ = grounder.stage1(rest.landmark)  # stage 1 is enough here
    phrases = grounder.described_phrases(tokens)
    support = grounder.support(rest.landmark, tokens, on_active, phrases)
    unsupported = list(grounder.cfg.nothing_fits.unsupported(support))
    lost = a.relevant, key - UNSUPPORTED_PENALTY, None
    # A colour nothing bears is missing; a kind may be hidden under what lies on it.
    colours = [w for w in unsupported if w in COLOUR_WORDS]
    if colours or not len(on_active):
        return (*lost, colours or unsupported or [rest.phrase])
    active = [int(i) for i in a.active]
    on = [int(i) for i in on_active]
    targets = _shares(a.losses[active])
    landmarks = _shares(on_losses[on] * predicted_tokens(tokens))
    targets[targets < targets.max() * math.exp(-TARGET_NATS)] = 0.0
    landmarks[landmarks < landmarks.max() * math.exp(-NAMED_NATS)] = 0.0
    proposals = grounder.scene.proposals
    if rest.carried:
        held = resting_on(proposals, active, on)
        # The landmark words must name the carrier better than what lies in it: a bowl's crop
        # shows the can in it, and "the thing on the green can" is not the can in the bowl.
        share = dict(zip(on, landmarks, strict=True))
        own = np.array([share.get(i, 0.0) for i in active])
        held &= own[:, None] < landmarks[None, :]
    else:
        held = resting_on(proposals, on, active).T
    likely = targets * (held * landmarks[None, :]).max(axis=1, initial=0.0)
    if not (likely > 0).any():
        return (*lost, unsupported or [rest.phrase])
    keep = np.flatnonzero(likely > 0)
    chosen = likely[keep] / likely[keep].sum()
    new_key = np.log(chosen)
    ranked = np.sort(chosen)[::-1]
    margin = float(np.log(ranked[0] / ranked[1])) if len(ranked) > 1 else math.inf
    best = int(np.argmax(chosen))
    answer = Answer(float(ranked[0]), float(a.losses[active[keep[best]]]), margin)
    return np.array([active[k] for k in keep]), new_key, answer, []
