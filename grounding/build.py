"""Builds the networks from a weights file, with the hyperparameters written once (ModelConfig).

python -c "from grounding.build import build_models; print(build_models().config)"
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import Tensor

from grounding.captioner import Captioner
from grounding.config import DEFAULT_WEIGHTS, ModelConfig
from grounding.crops import image_box, region_inputs
from grounding.encoder import RegionEncoder
from grounding.errors import GroundingError
from grounding.spatial import SpatialModel
from grounding.text import Vocab
from grounding.weights_file import check_weights, load_state

WEIGHTS_FORMAT = 1


@dataclass
class Models:
    """The vocabulary and the three networks that share it, plus their config."""

    vocab: Vocab
    encoder: RegionEncoder
    captioner: Captioner
    spatial: SpatialModel
    config: ModelConfig

    @torch.no_grad()
    def encode_regions(
        self, rgb: np.ndarray, depth: np.ndarray | None, K: np.ndarray, boxes: np.ndarray
    ) -> tuple[Tensor, Tensor, Tensor]:
        """(f (N, D), geom (N, GEOM_DIM), f_image (D,)) for (N, 4) XYXY pixel boxes of a frame
        (rgb (H, W, 3) uint8, depth (H, W) metres): the region features and the whole-image
        context feature, exactly as training computes them. depth None (an RGB-only image) is
        an all-zero depth channel and no metric size, as training shows it for a part of its
        images (TrainConfig.depth_dropout)."""
        if depth is None:
            depth = np.zeros(rgb.shape[:2], np.float32)
        h, w = depth.shape
        all_boxes = np.concatenate([np.asarray(boxes, np.float32).reshape(-1, 4), image_box(w, h)])
        crops, geom = region_inputs(rgb, depth, K, all_boxes, self.config.crop_size)
        f = self.encoder(crops, geom)
        return f[:-1], geom[:-1], f[-1]

    def state_dict(self) -> dict[str, Any]:
        """The weights file's content: plain dicts, lists and tensors (loads weights_only)."""
        return {
            "format": WEIGHTS_FORMAT,
            "config": asdict(self.config),
            "vocab": self.vocab.to_dict(),
            "encoder": self.encoder.state_dict(),
            "captioner": self.captioner.state_dict(),
            "spatial": self.spatial.state_dict(),
        }

    def save(self, path: Path) -> None:
        """Write the weights file atomically (a temp file beside it, then rename)."""
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        torch.save(self.state_dict(), tmp)
        tmp.replace(path)


def make_models(config: ModelConfig, vocab: Vocab) -> Models:
    """Fresh, randomly initialised networks (train mode) for `vocab`."""
    n = len(vocab)
    return Models(
        vocab=vocab,
        encoder=RegionEncoder(config.feat_dim, crop_size=config.crop_size),
        captioner=Captioner(
            n, config.feat_dim, config.word_dim, config.caption_hidden, config.max_caption_len
        ),  # fmt: skip
        spatial=SpatialModel(n, config.feat_dim, config.word_dim, config.spatial_hidden),
        config=config,
    )


def models_from_state(state: dict[str, Any]) -> Models:
    """Models (train mode) from `Models.state_dict()` output."""
    try:
        if state.get("format") != WEIGHTS_FORMAT:
            raise KeyError(f"format {state.get('format')!r}, expected {WEIGHTS_FORMAT}")
        models = make_models(ModelConfig(**state["config"]), Vocab.from_dict(state["vocab"]))
        models.encoder.load_state_dict(state["encoder"])
        captioner = dict(state["captioner"])
        # Weights from before the word prior (Captioner.learn_prior) judge support absolutely.
        captioner.setdefault("word_prior", torch.zeros(len(models.vocab)))
        # ... and from before word_kin each word by itself alone.
        captioner.setdefault("word_kin", torch.arange(len(models.vocab)))
        models.captioner.load_state_dict(captioner)
        models.spatial.load_state_dict(state["spatial"])
    except (KeyError, TypeError, RuntimeError) as exc:
        raise GroundingError(f"the weights do not fit these networks ({exc}).") from exc
    return models


def build_models(checkpoint: str | Path = DEFAULT_WEIGHTS) -> Models:
    """The networks from a weights file, in eval mode (loaded with weights_only=True)."""
    path = Path(checkpoint)
    check_weights(path)
    state = load_state(path)
    if not isinstance(state, dict):
        raise GroundingError(f"{path} is not a refground weights file.")
    models = models_from_state(state)
    for net in (models.encoder, models.captioner, models.spatial):
        net.eval()
    return models
