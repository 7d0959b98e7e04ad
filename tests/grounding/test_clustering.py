"""Relevancy clustering keeps the regions whose loss and METEOR both point at the query."""

from __future__ import annotations

import numpy as np
import pytest

from grounding.clustering import ClusterConfig, cluster_relevant, relevancy_points
from grounding.errors import GroundingError


def test_points_invert_loss_and_normalise_meteor() -> None:
    points = relevancy_points(np.array([1.0, 3.0, 5.0]), np.array([0.2, 0.6, 1.0]))
    np.testing.assert_allclose(points[:, 0], [1.0, 0.5, 0.0], atol=1e-4)
    np.testing.assert_allclose(points[:, 1], [0.0, 0.5, 1.0], atol=1e-4)


def test_cluster_nearest_one_one_is_kept() -> None:
    losses = np.array([5.0, 0.5, 4.8, 0.7, 6.0, 5.5, 0.6, 7.0, 8.0, 9.0, 10.0, 3.0])
    meteors = np.array([0.1, 0.9, 0.2, 0.8, 0.1, 0.1, 0.9, 0.0, 0.0, 0.0, 0.0, 0.3])
    result = cluster_relevant(losses, meteors)
    assert sorted(result.relevant.tolist()) == [1, 3, 6]
    assert result.relevant[0] == 1
    assert len(result.top) == 10 and 10 not in result.top.tolist()


def test_low_loss_alone_is_not_enough_when_meteor_disagrees() -> None:
    # Region 0 has the lowest loss but its caption shares nothing with the query; regions 1-3
    # are close in loss and share words, so the cluster nearest (1, 1) is theirs.
    losses = np.array([1.0, 1.1, 1.15, 1.2, 4.0, 4.5, 5.0])
    meteors = np.array([0.0, 0.9, 0.85, 0.9, 0.0, 0.1, 0.0])
    assert sorted(cluster_relevant(losses, meteors).relevant.tolist()) == [1, 2, 3]


def test_cap_and_single_region() -> None:
    losses = np.array([1.0, 1.01, 1.02, 1.03, 9.0])
    meteors = np.array([1.0, 1.0, 1.0, 1.0, 0.0])
    capped = cluster_relevant(losses, meteors, ClusterConfig(max_relevant=2))
    assert capped.relevant.tolist() == [0, 1]
    assert cluster_relevant(np.array([2.0]), np.array([0.0])).relevant.tolist() == [0]


def test_same_input_gives_same_clusters() -> None:
    rng = np.random.default_rng(3)
    losses, meteors = rng.random(10), rng.random(10)
    first = cluster_relevant(losses, meteors).relevant
    np.testing.assert_array_equal(first, cluster_relevant(losses, meteors).relevant)


def test_mismatched_inputs_are_refused() -> None:
    with pytest.raises(GroundingError, match="one loss and one METEOR"):
        cluster_relevant(np.array([1.0, 2.0]), np.array([0.5]))
    with pytest.raises(GroundingError, match="top_k"):
        ClusterConfig(top_k=0)


def test_hardly_differing_scores_stay_one_cluster_with_scales() -> None:
    # A query no caption speaks to ("the third thing from the left"): losses within 0.3 nats,
    # no METEOR. Plain min-max stretches them and K-means splits them; with least spreads and
    # a merge distance the whole top-k is passed on.
    losses = np.array([5.0, 5.05, 5.1, 5.2, 5.3])
    meteors = np.zeros(5)
    assert len(cluster_relevant(losses, meteors).relevant) < 5
    cfg = ClusterConfig(loss_scale=2.0, meteor_scale=0.5, merge_distance=0.25)
    assert sorted(cluster_relevant(losses, meteors, cfg).relevant.tolist()) == [0, 1, 2, 3, 4]
    # Clearly separated scores still split under the same settings.
    separated = cluster_relevant(np.array([1.0, 1.1, 4.0, 4.2, 4.5]), np.zeros(5), cfg)
    assert sorted(separated.relevant.tolist()) == [0, 1]
