"""Region encoder: a small CNN over each region's RGB-D crop, trained from scratch (paper §III-A
uses VGG-16 fc7; we cannot download it, DESIGN.md "Where we differ")."""

from __future__ import annotations

import torch
from torch import Tensor, nn

from grounding.config import CROP_SIZE
from grounding.crops import GEOM_DIM

# Scales that bring geom's size part (area fraction, width m, height m, depth m) to about 1.
_SIZE_SCALE = (10.0, 10.0, 10.0, 1.0)


def _block(c_in: int, c_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(c_in, c_out, 3, stride=2, padding=1), nn.ReLU())


class RegionEncoder(nn.Module):
    """crops (N, 4, S, S) float32 + geom (N, GEOM_DIM) -> f (N, feat_dim), layer-normalised.

    Four stride-2 conv blocks (S -> S/16), a linear layer over the flattened map, then the
    size part of geom (area, metric width/height/depth) joins; the box position does not, so
    f says what a region looks like and where it is comes from the box codes alone.
    """

    def __init__(
        self,
        feat_dim: int = 128,
        channels: tuple[int, ...] = (32, 64, 128, 128),
        crop_size: int = CROP_SIZE,
    ) -> None:
        super().__init__()
        self.feat_dim = feat_dim
        layers, c_in = [], 4
        for c_out in channels:
            layers.append(_block(c_in, c_out))
            c_in = c_out
        self.cnn = nn.Sequential(*layers)
        side = crop_size
        for _ in channels:
            side = (side + 1) // 2
        self.visual = nn.Sequential(nn.Flatten(), nn.Linear(c_in * side * side, 256), nn.ReLU())
        self.size = nn.Sequential(nn.Linear(4, 32), nn.ReLU())
        self.out = nn.Sequential(nn.Linear(256 + 32, feat_dim), nn.LayerNorm(feat_dim))
        self.size_scale: Tensor
        self.register_buffer("size_scale", torch.tensor(_SIZE_SCALE), persistent=False)

    def forward(self, crops: Tensor, geom: Tensor) -> Tensor:
        if geom.shape[-1] != GEOM_DIM:
            raise ValueError(f"geom must have {GEOM_DIM} columns, got {geom.shape[-1]}")
        size = self.size(geom[:, 4:8] * self.size_scale)
        return self.out(torch.cat([self.visual(self.cnn(crops)), size], dim=1))
