"""The two training objectives: stage 1's caption cross-entropy and stage 2's negative-margin
MIL loss (UMD RefExp, reference/grounding.md §1a-b), as modules DistributedDataParallel wraps."""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from grounding.captioner import Captioner
from grounding.encoder import RegionEncoder
from grounding.spatial import SpatialModel, combine_contexts
from grounding.text import Vocab
from grounding.trainsets import PairBatch, pair_matrix


class CaptionLoss(nn.Module):
    """Stage 1 objective: mean per-token cross-entropy of the descriptions given the crops,
    plus `attribute_weight` times the cross-entropy of linear heads on f that name each
    region's attributes (category, colour, size; label -1 = unknown). The heads exist only
    in training: they give the from-scratch encoder a direct signal for what descriptions
    are made of, where the caption loss alone reaches it through the LSTM."""

    def __init__(
        self,
        encoder: RegionEncoder,
        captioner: Captioner,
        attribute_sizes: tuple[int, ...] = (),
        attribute_weight: float = 0.0,
    ) -> None:
        super().__init__()
        self.encoder, self.captioner = encoder, captioner
        self.heads = nn.ModuleList(nn.Linear(encoder.feat_dim, n) for n in attribute_sizes)
        self.attribute_weight = attribute_weight

    def forward(
        self,
        crops: Tensor,
        geom: Tensor,
        owner: Tensor,
        inputs: Tensor,
        targets: Tensor,
        labels: Tensor,
    ) -> Tensor:
        f = self.encoder(crops, geom)
        lp = self.captioner.lm.sequence_sums(f[owner], inputs, targets)
        loss = -lp.sum() / (targets != Vocab.PAD).sum()
        for k, head in enumerate(self.heads):
            # Summed over the known labels only, yet every head stays in the graph (DDP).
            ce = F.cross_entropy(head(f), labels[:, k], ignore_index=-1, reduction="sum")
            loss = loss + self.attribute_weight * ce / (labels[:, k] >= 0).sum().clamp_min(1)
        return loss


class SpatialLoss(nn.Module):
    """Stage 2 objective (UMD "MIL-NM", reference/grounding.md §1a-b) on sentence-mean log p:
    -log p_pos + w_inv * hinge(inverted pairs) + w_neg * hinge(negative targets).

    The positive is a MIL bag over the target's contexts (the other candidates and the whole
    image), pooled by `bag`: max as UMD, or noisy-or as the test-time combination (paper
    Eq. 4). A negative target (another candidate) is scored with the whole image alone (UMD)
    or, `negative_context="all"`, as a bag of its own contexts, as it is at test time. The
    inverted pair is a landmark as target with the true target as its context. With
    `sharp_weight`, an expression that speaks of a landmark also asks the true target with
    that landmark to beat the true target with each other candidate (not a look-alike of the
    landmark) by the margin: the MIL bag alone lets every context of the true target pass
    as likely, so at test time a wrong target with many half-likely contexts wins noisy-or.
    The known contexts are the expression's landmarks (both of "between A and B" and of two
    relations, each at half weight), else the whole image."""

    def __init__(
        self,
        spatial: SpatialModel,
        margin: float,
        inverted_weight: float,
        negative_weight: float,
        context_weight: float,
        negative_context: str,
        bag: str,
        sharp_weight: float,
    ) -> None:
        super().__init__()
        self.spatial = spatial
        self.margin, self.bag, self.negative_context = margin, bag, negative_context
        self.weights = (inverted_weight, negative_weight, context_weight, sharp_weight)

    def forward(self, features: Tensor, batch: PairBatch) -> Tensor:
        lp = self.spatial.sequence_logprob(
            features[batch.t_rows], batch.b_t, features[batch.c_rows], batch.b_c,
            batch.inputs, batch.targets,
        )  # fmt: skip
        m = pair_matrix(batch, lp)  # (S, Kmax, Kmax + 1), the true target is candidate 0
        bags = combine_contexts(m, self.bag)  # (S, Kmax)
        pos = bags[:, 0]
        others = batch.valid.clone()
        others[:, 0] = False
        inverted = batch.landmark & others
        # Inverted pair: the landmark as target with the true target as its context.
        inv = m[:, :, 0]
        neg = bags if self.negative_context == "all" else m[:, :, -1]
        hinge_inv = F.relu(self.margin - (pos[:, None] - inv)).masked_fill(~inverted, 0.0)
        hinge_neg = F.relu(self.margin - (pos[:, None] - neg)).masked_fill(~others, 0.0)
        # The contexts the expression speaks of are known (its landmarks, else the image):
        # the target with each must be likely, and more likely than any other candidate with
        # it. Both landmarks of "between A and B" count: with the first alone, the true
        # target with the second was left to the MIL bag, and a look-alike far from it won.
        context_term = self._known_context(m, batch, batch.context, others)
        second = batch.context2 < m.shape[1]
        if second.any():
            term2 = self._known_context(m, batch, batch.context2, others)
            context_term = torch.where(second, 0.5 * (context_term + term2), context_term)
        w_inv, w_neg, w_ctx, _ = self.weights
        per_sentence = (
            w_ctx * context_term
            - pos
            + w_inv * hinge_inv.sum(1) / inverted.sum(1).clamp_min(1)
            + w_neg * hinge_neg.sum(1) / others.sum(1).clamp_min(1)
        )
        return per_sentence.mean()

    def _known_context(
        self, m: Tensor, batch: PairBatch, context: Tensor, others: Tensor
    ) -> Tensor:
        """(S,) the known-context term of one context column per expression (`context`): -log p
        of the true target with it, a hinge against each other candidate with it, and with
        `sharp_weight` a hinge of it against the true target's other contexts (a landmark
        context only; look-alikes of the landmarks are not asked)."""
        rows = torch.arange(len(m))
        known = m[rows, :, context]  # (S, Kmax): each candidate with that context
        hinge_ctx = F.relu(self.margin - (known[:, :1] - known)).masked_fill(~others, 0.0)
        term = -known[:, 0] + hinge_ctx.sum(1) / others.sum(1).clamp_min(1)
        w_sharp = self.weights[3]
        if w_sharp:
            kmax = m.shape[1]
            wrong = batch.valid & ~batch.landmark & (context < kmax)[:, None]
            wrong[:, 0] = False
            gap = known[:, :1] - m[:, 0, :kmax]  # the landmark against each other context
            hinge_sharp = F.relu(self.margin - gap).masked_fill(~wrong, 0.0)
            term = term + w_sharp * hinge_sharp.sum(1) / wrong.sum(1).clamp_min(1)
        return term
