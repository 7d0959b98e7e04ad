"""`refground train`: both networks from a data set, deterministic, resumable, also under torchrun.

Stage 1 trains the region encoder and the captioner jointly with cross-entropy on the region
descriptions; stage 2 freezes the encoder (features computed once) and trains the spatial
model with UMD RefExp's negative-margin loss (reference/grounding.md §1a-b).

    train(TrainConfig(data=Path("data/refground"), out=Path("runs/train")))
    torchrun --nproc_per_node 2 -m app.cli train --data DIR --out DIR   # gloo, CPU
"""

from __future__ import annotations

import json
import os
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
import torch.nn.functional as F
from torch import Tensor, nn
from torch.nn.parallel import DistributedDataParallel
from torch.utils.data import DistributedSampler
from tqdm import tqdm

from grounding.build import Models, make_models, models_from_state
from grounding.config import CHECKPOINT, METRICS, WEIGHTS, TrainConfig, dataset_root
from grounding.data import RefDataset, load_dataset
from grounding.encoder import RegionEncoder
from grounding.errors import GroundingError
from grounding.language_model import pack_sequences
from grounding.losses import CaptionLoss, SpatialLoss
from grounding.text import Vocab
from grounding.trainsets import (
    FILLERS,
    Caption,
    PairBatch,
    RegionTable,
    attribute_labels,
    augment_tokens,
    build_region_table,
    candidate_rows,
    caption_samples,
    expression_samples,
    pair_batch,
    split_image_ids,
    training_texts,
)
from grounding.validate import caption_accuracy, spatial_accuracy


@dataclass
class _Run:
    """One training run: DDP rank / world, the data, the networks and what to resume."""

    cfg: TrainConfig
    rank: int
    world: int
    ds: RefDataset
    table: RegionTable
    models: Models
    resume: dict[str, Any] | None
    log: list[dict[str, Any]] = field(default_factory=list)

    @property
    def main(self) -> bool:
        return self.rank == 0


def _distributed() -> tuple[int, int]:
    """(rank, world size), joining the gloo process group when torchrun started us."""
    world = int(os.environ.get("WORLD_SIZE", "1"))
    if world > 1 and not dist.is_initialized():
        dist.init_process_group("gloo")
    return (dist.get_rank(), world) if world > 1 else (0, 1)


def _seed_epoch(cfg: TrainConfig, stage: int, epoch: int) -> random.Random:
    """Seed torch for one epoch (dropout, flips) and return the epoch's sampling RNG, so a
    resumed run repeats exactly what an uninterrupted one does."""
    torch.manual_seed(cfg.seed * 1000 + stage * 100 + epoch)
    return random.Random(f"{cfg.seed}:{stage}:{epoch}")


def _batches(n: int, batch: int, run: _Run, epoch: int) -> list[list[int]]:
    """This rank's sample indices for one epoch in batches (DistributedSampler's shuffle).
    Not bucketed by length: the language model's packed recurrence computes no padding
    (language_model.ConditionedLM.sequence_sums), and a random share of 32 sentences costs
    each process about the same, where bucketed shares made a step wait for the longer one."""
    indices: list[int] = list(range(n))
    sampler: DistributedSampler[int] = DistributedSampler(
        indices,  # type: ignore[arg-type]  # a sized sequence is all it needs
        num_replicas=run.world,
        rank=run.rank,
        shuffle=True,
        seed=run.cfg.seed,
    )
    sampler.set_epoch(epoch)
    order = list(sampler)
    return [order[i : i + batch] for i in range(0, len(order), batch)]


def _stage(
    run: _Run,
    stage: int,
    epochs: int,
    loss_module: nn.Module,
    lr: float,
    decay: float,
    n_samples: int,
    batch_size: int,
    make_batch: Callable[[list[int], random.Random], tuple[Any, ...]],
) -> None:
    """The epoch loop both stages share: sharded batches (`batch_size` is a step's whole batch,
    each of the processes taking its share), Adam with its rate times `decay` each epoch,
    clipping, a checkpoint after every epoch (rank 0), resuming from one."""
    cfg = run.cfg
    params = [p for p in loss_module.parameters() if p.requires_grad]
    model = DistributedDataParallel(loss_module) if run.world > 1 else loss_module
    opt = torch.optim.Adam(params, lr=lr)
    # Decay per epoch, not towards a set end, so a run cut short is the start of a longer one.
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=decay)
    start = 0
    if run.resume is not None and run.resume["stage"] > stage:
        return
    if run.resume is not None and run.resume["stage"] == stage:
        opt.load_state_dict(run.resume["optimizer"])
        sched.load_state_dict(run.resume["scheduler"])
        # Training-only parts of the loss (stage 1's attribute heads) continue as they were.
        loss_module.load_state_dict(run.resume.get("loss_extra", {}), strict=False)
        start = run.resume["epoch"]
    share = max(1, batch_size // run.world)
    for epoch in range(start, epochs):
        rng = _seed_epoch(cfg, stage, epoch)
        loss_module.train()
        total, count = 0.0, 0
        bar = tqdm(_batches(n_samples, share, run, epoch), unit="batch",
                   desc=f"stage {stage} epoch {epoch + 1}/{epochs}",
                   disable=not (cfg.progress and run.main))  # fmt: skip
        for idx in bar:
            loss = model(*make_batch(idx, rng))
            opt.zero_grad()
            loss.backward()
            nn.utils.clip_grad_norm_(params, cfg.clip)
            opt.step()
            total, count = total + loss.item(), count + 1
            bar.set_postfix(loss=f"{total / count:.3f}")
        sched.step()
        run.log.append(
            {"stage": stage, "epoch": epoch + 1, "loss": round(total / max(count, 1), 4)}
        )
        if run.main:
            _save_checkpoint(run, stage, epoch + 1, opt, sched, _loss_extra(loss_module))
        if run.world > 1:
            dist.barrier()


def _loss_extra(loss_module: nn.Module) -> dict[str, Tensor]:
    """The loss module's own parameters, outside the networks (stage 1's attribute heads)."""
    return {k: v for k, v in loss_module.state_dict().items() if k.startswith("heads.")}


def _save_checkpoint(
    run: _Run, stage: int, epoch: int, opt: Any, sched: Any, loss_extra: dict[str, Tensor]
) -> None:
    """Networks, optimizer and schedule, the loss's own parameters, and where the run stands,
    to OUT/checkpoint.pt."""
    state = {
        "loss_extra": loss_extra,
        "models": run.models.state_dict(),
        "optimizer": opt.state_dict(),
        "scheduler": sched.state_dict(),
        "stage": stage,
        "epoch": epoch,
        "log": run.log,
        "train": run.cfg.to_dict(),
    }
    _atomic_save(state, run.cfg.out / CHECKPOINT)


def _atomic_save(obj: Any, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    torch.save(obj, tmp)
    tmp.replace(path)


def _shift(crops: Tensor, jitter: int) -> Tensor:
    """Each crop moved by up to `jitter` pixels each way (edges repeated), as a segmented
    proposal's box sits a little off the annotated one."""
    if jitter <= 0:
        return crops
    side = crops.shape[-1]
    padded = F.pad(crops, (jitter,) * 4, mode="replicate")
    dx, dy = torch.randint(0, 2 * jitter + 1, (2, len(crops))).tolist()
    return torch.stack(
        [p[:, y : y + side, x : x + side] for p, x, y in zip(padded, dx, dy, strict=True)]
    )


def _caption_batch(
    table: RegionTable, labels: Tensor, samples: list[Caption], jitter: int
) -> tuple[Tensor, ...]:
    """Crops (randomly mirrored: descriptions say nothing of left and right; shifted by up to
    `jitter` px), geometry, every description of each region with the index of its region
    (owner), and the regions' attribute labels."""
    rows = torch.tensor([s.row for s in samples])
    crops = table.crops[rows].float()
    flip = torch.rand(len(rows)) < 0.5
    crops[flip] = crops[flip].flip(-1)
    crops = _shift(crops, jitter)
    owner = torch.tensor([i for i, s in enumerate(samples) for _ in s.descriptions])
    inputs, targets = pack_sequences([d for s in samples for d in s.descriptions])
    return crops, table.geom[rows], owner, inputs, targets, labels[rows]


@torch.no_grad()
def region_features(encoder: RegionEncoder, table: RegionTable, batch: int = 256) -> Tensor:
    """(M, D) features of every table row, the encoder in eval mode."""
    encoder.eval()
    out = [
        encoder(table.crops[i : i + batch].float(), table.geom[i : i + batch])
        for i in range(0, len(table.geom), batch)
    ]
    return torch.cat(out)


def _load_resume(cfg: TrainConfig) -> dict[str, Any] | None:
    path = cfg.out / CHECKPOINT
    if not cfg.resume or not path.is_file():
        return None
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises several types for a corrupt file
        raise GroundingError(f"cannot resume: {path} is not a checkpoint ({exc}).") from exc
    return state


def train(cfg: TrainConfig) -> dict[str, Any]:
    """Train both networks on cfg.data and write cfg.out/refground.pt; returns the metrics
    (per-epoch losses, validation accuracies, seconds) also written to cfg.out/metrics.json."""
    start = time.perf_counter()
    torch.set_num_threads(cfg.threads)
    rank, world = _distributed()
    torch.manual_seed(cfg.seed)
    ds = load_dataset(dataset_root(cfg.data), cfg.split_by, dataset=cfg.dataset)
    train_ids, val_ids = split_image_ids(ds, "train"), split_image_ids(ds, "val")
    resume = _load_resume(cfg)
    if resume is not None:
        models = models_from_state(resume["models"])
    else:
        vocab = Vocab.build(training_texts(ds, set(train_ids)), min_count=cfg.min_word_count)
        models = make_models(cfg.model, vocab)
    table = build_region_table(
        ds,
        train_ids + val_ids,
        cfg.model.crop_size,
        cfg.progress and rank == 0,
        depth_dropout=cfg.depth_dropout,
        seed=cfg.seed,
    )
    run = _Run(cfg, rank, world, ds, table, models, resume, list(resume["log"]) if resume else [])

    captions = caption_samples(ds, table, models.vocab, set(train_ids))
    labels, attribute_sizes = attribute_labels(ds, table)
    if resume is None:
        models.captioner.learn_words([d for c in captions for d in c.descriptions], models.vocab)
        models.captioner.learn_kin(
            [c.descriptions for c in captions], labels[[c.row for c in captions]]
        )
    caption_loss = CaptionLoss(
        models.encoder, models.captioner, attribute_sizes, cfg.attribute_weight
    )
    _stage(run, 1, cfg.caption_epochs, caption_loss, cfg.caption_lr, cfg.lr_decay, len(captions),
           cfg.caption_batch, lambda idx, rng: _caption_batch(
               table, labels, [captions[i] for i in idx], cfg.crop_jitter))  # fmt: skip

    features = region_features(models.encoder, table)
    expressions = expression_samples(ds, table, models.vocab, ("train",), cfg.max_candidates)

    fillers = [models.vocab.word_id(w) for w in FILLERS if w in models.vocab]
    codes: dict[tuple[int, ...], Tensor] = {}

    def spatial_batch(idx: list[int], rng: random.Random) -> tuple[Tensor, PairBatch]:
        chosen = [
            replace(e, tokens=augment_tokens(
                e.tokens, rng, fillers, cfg.word_dropout, cfg.filler_prob))
            for e in (expressions[i] for i in idx)
        ]  # fmt: skip
        cands = [candidate_rows(s, rng, cfg.extra_prob, cfg.max_candidates) for s in chosen]
        every = cfg.negative_context == "all"
        return features, pair_batch(chosen, cands, table.geom, every, codes)

    spatial_loss = SpatialLoss(models.spatial, **cfg.spatial_loss())
    _stage(run, 2, cfg.spatial_epochs, spatial_loss, cfg.spatial_lr, cfg.stage2_decay,
           len(expressions),
           cfg.spatial_batch, spatial_batch)  # fmt: skip

    for net in (models.encoder, models.captioner, models.spatial):
        net.eval()
    train_rows = sorted(
        table.row[a] for i in train_ids for a in table.image_anns[i] if a in table.row
    )
    models.captioner.learn_prior(features[train_rows])
    metrics: dict[str, Any] = {"log": run.log, "train": cfg.to_dict()}
    if rank == 0:
        val = expression_samples(ds, table, models.vocab, ("val",), cfg.max_candidates)
        metrics["val_caption_argmin"] = caption_accuracy(models, features, table, ds, "val")
        metrics["val_spatial"] = spatial_accuracy(models, features, table, val)
        metrics["seconds"] = round(time.perf_counter() - start, 1)
        models.save(cfg.out / WEIGHTS)
        (cfg.out / METRICS).write_text(json.dumps(metrics, indent=1))
    if world > 1:
        dist.barrier()
    return metrics
