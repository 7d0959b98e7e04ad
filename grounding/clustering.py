"""Relevancy clustering (paper §III-B): keep the top-k regions whose stage-1 loss and METEOR
agree that they are what the query talks about.

The top k regions by caption loss become points (inverted normalised loss, normalised
METEOR of caption vs query); K-means with K = 2 splits them and the cluster holding the
point nearest (1, 1) is passed on, as INGRESS's `k_means()` does (reference/grounding.md §3).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
from sklearn.cluster import KMeans
from sklearn.exceptions import ConvergenceWarning

from grounding.errors import GroundingError

# Normalisation guard of INGRESS: 1 - (l - min) / (max - min + 1e-5) (reference/grounding.md §3).
_EPS = 1e-5
ANCHORS = ("point", "loss")


@dataclass(frozen=True)
class ClusterConfig:
    """top_k regions by loss are clustered (paper: k = 10); the relevant cluster keeps at most
    `max_relevant` of its points nearest (1, 1) and at least `min_relevant`.

    loss_scale (nats) and meteor_scale: the least spread that normalisation divides by, so a
    top-k whose raw scores hardly differ stays bunched instead of being stretched to [0, 1]
    (0 = INGRESS's plain min-max); merge_distance: when the two K-means centres are closer
    than this, the top-k is one cluster (0 = always two); meteor_weight: how much the METEOR
    axis counts against the loss axis in K-means (1 = INGRESS); anchor: which cluster goes on,
    "point" = the one holding the point nearest (1, 1) (INGRESS), "loss" = the one holding
    the lowest-loss region; near_loss (nats): top-k regions whose loss is within this of the
    best join the relevant cluster (look-alikes K-means split off; 0 = none); phrases: a
    query of several caption phrases ("the bowl in front of the green package") also keeps
    each phrase's own relevant cluster (Grounder.relevant), so that both the objects it
    speaks of and its landmarks reach stage 2, as they do in training."""

    top_k: int = 10
    max_relevant: int = 10
    min_relevant: int = 1
    loss_scale: float = 0.0
    meteor_scale: float = 0.0
    merge_distance: float = 0.0
    meteor_weight: float = 1.0
    anchor: str = "point"
    near_loss: float = 0.0
    phrases: bool = True
    seed: int = 0
    n_init: int = 3

    def __post_init__(self) -> None:
        if self.top_k < 1:
            raise GroundingError(f"top_k must be >= 1, got {self.top_k}.")
        if not 1 <= self.min_relevant <= self.max_relevant:
            raise GroundingError(
                f"need 1 <= min_relevant <= max_relevant, got {self.min_relevant} and "
                f"{self.max_relevant}."
            )
        if self.n_init < 1:
            raise GroundingError(f"n_init must be >= 1, got {self.n_init}.")
        if self.anchor not in ANCHORS:
            raise GroundingError(
                f"anchor must be one of {', '.join(ANCHORS)}, got {self.anchor!r}."
            )
        for name in ("loss_scale", "meteor_scale", "merge_distance", "meteor_weight", "near_loss"):
            if not getattr(self, name) >= 0:
                raise GroundingError(f"{name} must be >= 0, got {getattr(self, name)}.")


@dataclass(frozen=True)
class Clustering:
    """What the clustering saw and kept; indices refer to the arrays passed in.

    top: (k,) int, the top-k regions by loss, best first; points: (k, 2) float, (inverted
    normalised loss, normalised METEOR) of those regions; relevant: int indices of the kept
    regions, nearest (1, 1) first."""

    top: np.ndarray
    points: np.ndarray
    relevant: np.ndarray


def min_max(values: np.ndarray, scale: float = 0.0) -> np.ndarray:
    """(v - min) / max(max - min + 1e-5, scale): in [0, 1), all 0 when the values are equal."""
    values = np.asarray(values, dtype=np.float64)
    return (values - values.min()) / max(values.max() - values.min() + _EPS, scale)


def relevancy_points(
    losses: np.ndarray, meteors: np.ndarray, loss_scale: float = 0.0, meteor_scale: float = 0.0
) -> np.ndarray:
    """(N, 2): inverted normalised loss `1 - (l-min)/(max-min+1e-5)` and min-max METEOR
    (reference/grounding.md §3), with the least spreads of ClusterConfig."""
    return np.stack([1.0 - min_max(losses, loss_scale), min_max(meteors, meteor_scale)], axis=1)


def cluster_relevant(
    losses: np.ndarray, meteors: np.ndarray, cfg: ClusterConfig | None = None
) -> Clustering:
    """Split the top-k regions by (loss, METEOR) into relevant / irrelevant.

    losses: (N,) stage-1 mean per-token NLL of the query per region (lower = more relevant);
    meteors: (N,) METEOR(caption_i, query). N >= 1.
    """
    cfg = cfg or ClusterConfig()
    losses = np.asarray(losses, dtype=np.float64)
    meteors = np.asarray(meteors, dtype=np.float64)
    if losses.ndim != 1 or losses.shape != meteors.shape or len(losses) == 0:
        raise GroundingError(
            f"need one loss and one METEOR per region, got shapes {losses.shape} and "
            f"{meteors.shape}."
        )
    top = np.argsort(losses, kind="stable")[: cfg.top_k]
    points = relevancy_points(losses[top], meteors[top], cfg.loss_scale, cfg.meteor_scale)
    weighted = points * np.array([1.0, cfg.meteor_weight])
    distance = np.linalg.norm(weighted - np.array([1.0, cfg.meteor_weight]), axis=1)
    if len(top) < 2 or np.ptp(weighted, axis=0).max() < _EPS:
        labels = np.zeros(len(top), dtype=int)
    else:
        with warnings.catch_warnings():
            # Fewer distinct points than clusters: K-means still labels them, which is all we use.
            warnings.simplefilter("ignore", ConvergenceWarning)
            kmeans = KMeans(n_clusters=2, n_init=cfg.n_init, random_state=cfg.seed)
            labels = kmeans.fit_predict(weighted)
        centres = kmeans.cluster_centers_
        if np.linalg.norm(centres[0] - centres[1]) < cfg.merge_distance:
            labels = np.zeros(len(top), dtype=int)
    anchor = 0 if cfg.anchor == "loss" else int(np.argmin(distance))
    chosen = labels == labels[anchor]
    if cfg.near_loss > 0:
        chosen |= losses[top] <= losses[top[0]] + cfg.near_loss
    order = np.argsort(distance, kind="stable")
    inside = [i for i in order if chosen[i]][: cfg.max_relevant]
    if len(inside) < cfg.min_relevant:
        inside = list(order[: cfg.min_relevant])
    return Clustering(top=top, points=points, relevant=top[np.array(inside, dtype=int)])
