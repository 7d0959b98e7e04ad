"""Stage 2's pair scores to a ranking: pair posteriors, noisy-or or max per target, rank shares.

    key, prob = combine_pairs(pair_logprobs, predicted_tokens(tokens), "noisy-or")
    shares = rank_shares(key)      # each relevant candidate's share, summing to 1

Higher key = better; the keys order the relevant candidates of `Grounder.query`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch

from grounding.config import check_combine
from grounding.language_model import as_token_list

# A pair's posterior is kept below 1 so that log(1 - p) stays finite in noisy-or.
_P_MAX = 1.0 - 1e-12


def pair_posterior(pair_logprobs: np.ndarray, length: int) -> np.ndarray:
    """(R, C) p(R_t, R_c | S, I) of every target/context pair (paper Eq. 3-4) from their
    stage-2 mean log p per token (R, C) of an expression of `length` predicted tokens (its
    words and EOS): Bayes with a uniform prior over the pairs, p(S | R_t, R_c, I) normalised
    over them (-inf pairs get 0)."""
    lp = np.asarray(pair_logprobs, dtype=np.float64).reshape(len(pair_logprobs), -1)
    seq = max(int(length), 1) * lp  # log p(S | pair): the mean is per token
    finite = np.isfinite(seq)
    if not finite.any():
        return np.zeros_like(seq)
    post = np.where(finite, np.exp(seq - seq[finite].max()), 0.0)
    return post / post.sum()


def combine_pairs(
    pair_logprobs: np.ndarray, length: int, combine: str = "noisy-or"
) -> tuple[np.ndarray, np.ndarray]:
    """Per-target (rank keys, probabilities), both (R,), from (R, C) pair mean log-probs of
    an expression of `length` predicted tokens, through the pairs' posterior (`pair_posterior`).

    noisy-or: `1 - prod_c(1 - p(R_t, R_c | S, I))` over the target's contexts (paper Eq. 4),
    ranked by `-sum log(1 - p)` so that near-certain targets do not tie at 1.0 in floating
    point; max: `max_c p(R_t, R_c | S, I)` (Eq. 3), ranked by the best pair's mean log p.
    Higher key = better. UMD RefExp combines geometric-mean word probabilities instead
    (reference/grounding.md §1d): a sentence whose landmark words fit a context badly keeps
    a middling mean, so a wrong target with many half-likely contexts won noisy-or; the
    posterior weighs whole sentences and lifted noisy-or from 95.25 to 95.88 % on val.
    """
    check_combine(combine)
    lp = np.asarray(pair_logprobs, dtype=np.float64).reshape(len(pair_logprobs), -1)
    post = pair_posterior(lp, length)
    if combine == "max":
        key = lp.max(axis=1) if lp.shape[1] else np.full(len(lp), -np.inf)
        return key, post.max(axis=1) if lp.shape[1] else np.zeros(len(lp))
    key = -np.log1p(-np.clip(post, 0.0, _P_MAX)).sum(axis=1)
    return key, -np.expm1(-key)


# The candidates a query's words name: rank key within this of the best (a tenth of its share).
NAMED_NATS = 2.3


def rank_shares(key: np.ndarray) -> np.ndarray:
    """(R,) each relevant candidate's share of the ranking: a softmax of the rank keys (finite:
    every target has the whole image as a context)."""
    return torch.softmax(torch.as_tensor(key, dtype=torch.float64), dim=0).numpy()


def predicted_tokens(tokens: Sequence[int]) -> int:
    """How many tokens stage 2 predicts for a query: its known words and EOS."""
    return len(as_token_list(tokens)) + 1
