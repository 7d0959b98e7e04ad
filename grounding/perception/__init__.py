"""Object proposals from one RGB-D frame: the table plane by RANSAC, the pixels above it cut into
objects by connected components on the image grid (depth and colour edges), fragments of one
object merged over a region adjacency graph (bounded time on any frame), and what does not rest
on the table dropped.

    from grounding.frame import load_frame
    from grounding.perception import propose
    proposals = propose(load_frame("scene/"))   # [Proposal(box, mask, centroid, extent, yaw)]
"""

from grounding.perception.config import PerceptionConfig
from grounding.perception.proposals import (
    Proposal,
    ProposalStats,
    proposals_from_boxes,
    propose,
    propose_with_stats,
)

__all__ = [
    "PerceptionConfig",
    "Proposal",
    "ProposalStats",
    "propose",
    "propose_with_stats",
    "proposals_from_boxes",
]
