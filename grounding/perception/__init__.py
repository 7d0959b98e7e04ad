"""Object proposals from one RGB-D frame: the table plane by RANSAC, the pixels above it cut into
objects by connected components on the image grid (depth and colour edges), fragments of one
object merged over a region adjacency graph (bounded time on any frame), what does not rest on
the table dropped, and each object's box grown over the border its depth lost (`border`).
`balance` undoes a camera's white balance and exposure against the table (`colour`).

    from grounding.frame import load_frame
    from grounding.perception import propose
    proposals = propose(load_frame("scene/"))   # [Proposal(box, mask, centroid, extent, yaw)]
"""

from grounding.perception.colour import balance
from grounding.perception.config import PerceptionConfig
from grounding.perception.proposals import (
    Proposal,
    ProposalStats,
    proposals_from_boxes,
    propose,
    propose_with_stats,
)

__all__ = [
    "balance",
    "PerceptionConfig",
    "Proposal",
    "ProposalStats",
    "propose",
    "propose_with_stats",
    "proposals_from_boxes",
]
