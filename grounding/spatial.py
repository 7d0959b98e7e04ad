"""Stage 2, the spatial model (paper §III-C, after UMD RefExp): an LSTM over
[f_t, b_t, f_c, b_c] that gives p(expression | target, context) for each pair of candidates.

A candidate's code b says where it stands in the image *and among the candidates*: the image
box code, the box normalised by the union of the candidates (as INGRESS does,
reference/grounding.md §3), its metric size and depth, and how many candidates lie to its
left / right, are closer / farther, bigger / smaller. The pair's relative geometry is worked
out from the two codes. With these, "the second cup from the left", "the leftmost cup" and
"the biggest bowl" are learnable from the pairs with the whole image as context.

    codes = candidate_codes(geom[relevant])           # geom from crops.region_inputs
    lp = spatial.pair_logprobs(f[relevant], codes, f_image, vocab.encode(query))
    # lp (K, K + 1): [i, j] target i with context j, column K the whole image, -inf diagonal
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch import Tensor, nn

from grounding.boxes import IMAGE_BOX_CODE, check_boxes, code_in_frame
from grounding.config import COMBINES
from grounding.crops import GEOM_DIM
from grounding.errors import GroundingError
from grounding.language_model import ConditionedLM

# Candidate code layout (CODE_DIM columns): box code, relative code, metric part (width,
# height, depth, camera x, y), the six neighbour counts (scaled), as fractions, as one-hots of
# 0 / 1 / 2 (for "second", "third"), the number of other candidates, the whole-image flag.
_BOX, _REL, _METRIC, COUNTS, _FRACS, _ONE_HOT, _NUM, _IS_IMAGE = 0, 5, 10, 15, 21, 27, 45, 46
CODE_DIM = 47
PAIR_DIM = 12
_ONE_HOT_LEVELS = 3
# Counts of other candidates are scaled by this (a typical candidate set has up to ~5).
COUNT_SCALE = 0.25


def candidate_codes(geom: Tensor) -> Tensor:
    """(K, CODE_DIM) codes of K >= 1 candidates from their geom rows (K, GEOM_DIM) of
    crops.region_inputs. The codes depend on the whole candidate set: compute them over
    exactly the candidates that are compared (the relevant cluster)."""
    if geom.ndim != 2 or geom.shape[1] != GEOM_DIM or len(geom) == 0:
        raise GroundingError(
            f"candidate_codes needs (K >= 1, {GEOM_DIM}) geom, got {tuple(geom.shape)}."
        )
    # In numpy: the sets are small, and torch's per-operation overhead made this a third of
    # a training step's batch building.
    g = geom.detach().float().numpy()
    k = len(g)
    norm_boxes = g[:, :4]
    check_boxes(norm_boxes)
    x0, y0 = norm_boxes[:, :2].min(axis=0)
    x1, y1 = norm_boxes[:, 2:].max(axis=0)
    rel = code_in_frame(norm_boxes, x0, y0, x1 - x0, y1 - y0)
    width_m, height_m, depth_m, x_m, y_m = g[:, 5:].T
    has_depth = bool((depth_m > 0).all())
    cx = np.float32(0.5) * (norm_boxes[:, 0] + norm_boxes[:, 2])
    # Nearness: metric depth when every candidate has one, else the box's bottom edge.
    far = depth_m if has_depth else -norm_boxes[:, 3]
    size = width_m * width_m * height_m if has_depth else g[:, 4]
    counts = []
    for key in (cx, far, size):
        counts += [(key[None, :] < key[:, None]).sum(axis=1),  # others with a smaller key
                   (key[None, :] > key[:, None]).sum(axis=1)]  # fmt: skip
    # left, right, closer, farther, smaller, bigger
    c = np.stack(counts, axis=1)
    one_hot = np.stack([c == n for n in range(_ONE_HOT_LEVELS)], axis=2).reshape(k, -1)
    c = c.astype(np.float32)
    frac = c / np.float32(max(k - 1, 1))
    num = np.full((k, 1), (k - 1) * COUNT_SCALE, dtype=np.float32)
    ten = np.float32(10.0)
    metric = np.stack([ten * width_m, ten * height_m, depth_m, ten * x_m, ten * y_m], axis=1)
    parts = [g[:, :5], rel, metric, c * np.float32(COUNT_SCALE), frac,
             one_hot.astype(np.float32), num, np.zeros((k, 1), np.float32)]  # fmt: skip
    return torch.from_numpy(np.concatenate(parts, axis=1))


def image_code() -> Tensor:
    """(CODE_DIM,) the code of the whole-image context: box [0, 0, 1, 1, 1], flagged as image."""
    code = torch.zeros(CODE_DIM)
    code[_BOX : _BOX + 5] = torch.tensor(IMAGE_BOX_CODE)
    code[_REL : _REL + 5] = torch.tensor(IMAGE_BOX_CODE)
    code[_IS_IMAGE] = 1.0
    return code


def pair_geometry(b_t: Tensor, b_c: Tensor) -> Tensor:
    """(P, PAIR_DIM) where the context stands relative to the target; zeros for the image."""
    rt, rc = b_t[:, _REL : _REL + 4], b_c[:, _REL : _REL + 4]
    wt, wc = (rt[:, 2] - rt[:, 0]).clamp_min(1e-3), (rc[:, 2] - rc[:, 0]).clamp_min(1e-3)
    ht, hc = (rt[:, 3] - rt[:, 1]).clamp_min(1e-3), (rc[:, 3] - rc[:, 1]).clamp_min(1e-3)
    dcx = 0.5 * (rc[:, 0] + rc[:, 2] - rt[:, 0] - rt[:, 2])
    dcy = 0.5 * (rc[:, 1] + rc[:, 3] - rt[:, 1] - rt[:, 3])
    overlap = (torch.minimum(rt[:, 2], rc[:, 2]) - torch.maximum(rt[:, 0], rc[:, 0])).clamp_min(0)
    overlap = overlap / torch.minimum(wt, wc)
    # Metric (decimetres): offset in camera x, y, depth, distance, and the gap between the
    # objects' sides (distance less half their widths), for "near", "next to", "behind".
    mt, mc = b_t[:, _METRIC : _METRIC + 5], b_c[:, _METRIC : _METRIC + 5]
    with_depth = ((mt[:, 2] > 0) & (mc[:, 2] > 0)).float()[:, None]
    offset = torch.stack(
        [mc[:, 3] - mt[:, 3], mc[:, 4] - mt[:, 4], 10.0 * (mc[:, 2] - mt[:, 2])], 1
    )
    offset = offset * with_depth
    dist = offset.norm(dim=1, keepdim=True)
    gap = (dist - 0.5 * (mt[:, :1] + mc[:, :1])) * with_depth
    geo = torch.cat(
        [
            torch.stack([dcx, dcy, rc[:, 0] - rt[:, 2], rt[:, 0] - rc[:, 2], overlap], dim=1),
            torch.stack([torch.log(wc / wt), torch.log(hc / ht)], dim=1),
            offset,
            dist,
            gap,
        ],
        dim=1,
    )
    return geo * (1.0 - b_c[:, _IS_IMAGE : _IS_IMAGE + 1])


# p = exp(mean log p) is kept below 1 so that log(1 - p) stays finite in noisy-or.
_P_MAX = 1.0 - 1e-6


def combine_contexts(lp: Tensor, how: str = "noisy-or") -> Tensor:
    """Per-target scores (...,) from pair log-probs lp (..., C) over C contexts (-inf = none):
    log(1 - prod_j(1 - p_j)) for noisy-or (paper Eq. 4), max_j log p_j for max
    (reference/grounding.md §1d), with p_j = exp(lp_j) the geometric-mean word probability:
    UMD's pooling, which the training bag (losses.SpatialLoss) and stage 2's validation use.
    At test time the grounder combines the pairs' posteriors (grounder.combine_pairs)."""
    if how == "max":
        return lp.max(dim=-1).values
    if how != "noisy-or":
        raise GroundingError(f"unknown combine {how!r}; valid: {', '.join(COMBINES)}.")
    miss = torch.log1p(-lp.exp().clamp_max(_P_MAX)).sum(dim=-1)  # log prod(1 - p)
    return torch.log((-torch.expm1(miss)).clamp_min(1e-30))


class SpatialModel(nn.Module):
    """p(expression | target, context): f_* (P, feat_dim) region features, b_* (P, CODE_DIM)."""

    def __init__(
        self,
        vocab_size: int,
        feat_dim: int = 128,
        word_dim: int = 64,
        hidden: int = 256,
        pair_dim: int = 256,
    ) -> None:
        super().__init__()
        self.feat = nn.Sequential(nn.Linear(feat_dim, 64), nn.ReLU())
        self.pair = nn.Sequential(nn.Linear(2 * 64 + 2 * CODE_DIM + PAIR_DIM, pair_dim), nn.ReLU())
        self.lm = ConditionedLM(vocab_size, pair_dim, word_dim=word_dim, hidden=hidden)

    def condition(self, f_t: Tensor, b_t: Tensor, f_c: Tensor, b_c: Tensor) -> Tensor:
        """(P, pair_dim) the pair's conditioning vector."""
        x = [self.feat(f_t), b_t, self.feat(f_c), b_c, pair_geometry(b_t, b_c)]
        return self.pair(torch.cat(x, dim=1))

    def sequence_logprob(
        self, f_t: Tensor, b_t: Tensor, f_c: Tensor, b_c: Tensor, inputs: Tensor, targets: Tensor
    ) -> Tensor:
        """(P,) mean per-token log p of each pair's own teacher-forced sequence (inputs /
        targets (P, T), PAD-padded); for training and batched validation."""
        return self.lm.sequence_logprob(self.condition(f_t, b_t, f_c, b_c), inputs, targets)

    @torch.no_grad()
    def logprob(
        self, f_t: Tensor, b_t: Tensor, f_c: Tensor, b_c: Tensor, tokens: Tensor | Sequence[int]
    ) -> Tensor:
        """(P,) mean per-token log p of the expression `tokens` (T,) (EOS included, UNK
        dropped) for each target/context pair."""
        return self.lm.mean_logprob(self.condition(f_t, b_t, f_c, b_c), tokens)

    @torch.no_grad()
    def pair_logprobs(
        self, f: Tensor, codes: Tensor, f_image: Tensor, tokens: Tensor | Sequence[int]
    ) -> Tensor:
        """(K, K + 1) `logprob` of every target i with every context j among K candidates
        (f (K, D), codes (K, CODE_DIM) from `candidate_codes`); column K is the whole image
        (f_image (D,)); the diagonal (a candidate as its own context) is -inf."""
        k = len(f)
        f_ctx = torch.cat([f, f_image.reshape(1, -1)])
        b_ctx = torch.cat([codes, image_code()[None]])
        ti, ci = torch.meshgrid(torch.arange(k), torch.arange(k + 1), indexing="ij")
        lp = self.logprob(f[ti.flatten()], codes[ti.flatten()], f_ctx[ci.flatten()],
                          b_ctx[ci.flatten()], tokens).reshape(k, k + 1)  # fmt: skip
        return lp.masked_fill(ti == ci, float("-inf"))
