"""Network-level validation with ground-truth boxes: how often each stage alone picks the target.

Stage 1: argmin of the caption loss over all the image's objects (paper Eq. 2). Stage 2: the
top target by noisy-or / max over its contexts (paper Eq. 4, reference/grounding.md §1d),
among the candidates relevancy clustering should pass on (the look-alikes and landmarks).
"""

from __future__ import annotations

import random
from collections import defaultdict

import torch
from torch import Tensor

from grounding.build import Models
from grounding.data import RefDataset
from grounding.spatial import combine_contexts
from grounding.trainsets import Expression, RegionTable, candidate_rows, pair_batch, pair_matrix


@torch.no_grad()
def caption_accuracy(
    models: Models, features: Tensor, table: RegionTable, ds: RefDataset, split: str
) -> dict[str, float]:
    """Stage-1 argmin accuracy on `split`: appearance expressions, and all expressions."""
    models.captioner.eval()
    hits: dict[str, list[bool]] = defaultdict(list)
    for ref in ds.refs:
        if ref["split"] != split or ref["ann_id"] not in table.row:
            continue
        anns = table.image_anns[ref["image_id"]]
        f = features[[table.row[a] for a in anns]]
        for s in ref["sentences"]:
            nll = models.captioner.nll(f, models.vocab.encode(s["sent"]))
            hit = anns[int(nll.argmin())] == ref["ann_id"]
            hits["all"].append(hit)
            if s.get("kind") == "appearance":
                hits["appearance"].append(hit)
    return {k: round(sum(v) / len(v), 4) for k, v in hits.items() if v}


@torch.no_grad()
def spatial_accuracy(
    models: Models, features: Tensor, table: RegionTable, samples: list[Expression], batch: int = 64
) -> dict[str, dict[str, float]]:
    """Stage-2 accuracy per expression kind (and "all") with noisy-or and max, each expression's
    candidates being its look-alikes and landmarks (no strays)."""
    models.spatial.eval()
    rng = random.Random(0)  # unused: no strays are drawn with extra_prob 0
    hits: dict[str, dict[str, list[bool]]] = {
        "noisy-or": defaultdict(list),
        "max": defaultdict(list),
    }
    for i in range(0, len(samples), batch):
        chosen = samples[i : i + batch]
        cands = [candidate_rows(s, rng, 0.0, len(s.group) + len(s.landmarks)) for s in chosen]
        pb = pair_batch(chosen, cands, table.geom)
        lp = models.spatial.sequence_logprob(
            features[pb.t_rows], pb.b_t, features[pb.c_rows], pb.b_c, pb.inputs, pb.targets
        )
        m = pair_matrix(pb, lp)
        for how, table_hits in hits.items():
            score = combine_contexts(m, how).masked_fill(~pb.valid, float("-inf"))
            # A hit needs the target (candidate 0) strictly ahead: ties count as misses. A
            # batch of lone targets (RefCOCO's look-alikes are its category) has no rivals.
            rivals = score[:, 1:]
            if rivals.shape[1]:
                ahead = score[:, 0] > rivals.max(dim=1).values
            else:
                ahead = score[:, 0] > float("-inf")
            for s, hit in zip(chosen, ahead.tolist(), strict=True):
                table_hits["all"].append(hit)
                table_hits[s.kind or "refcoco"].append(hit)
    return {
        how: {k: round(sum(v) / len(v), 4) for k, v in sorted(h.items())} for how, h in hits.items()
    }
