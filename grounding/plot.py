"""The relevancy-clustering scatter of the paper's Fig. 3: the top-k regions of one query in
(inverted normalised loss, normalised METEOR), red = relevant, blue = irrelevant, each labelled
with its generated caption.

    plot_clustering(grounder.analyse("the red cup"), grounder.scene.captions, "cluster.png")
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Sequence
from pathlib import Path

from grounding.errors import GroundingError
from grounding.grounder import Analysis


def plot_clustering(
    analysis: Analysis, captions: Sequence[str], path: str | Path, title: str = ""
) -> Path:
    """Write the scatter as a PNG at `path` (atomically: a temp file beside it, then rename)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise GroundingError(f"the plot file must end in .png, got {path}.")
    if not path.parent.is_dir():
        raise GroundingError(f"cannot write {path}: folder {path.parent} does not exist.")
    fig, ax = plt.subplots(figsize=(7.0, 5.5), dpi=100)
    clustering = analysis.clustering
    if clustering is not None:
        relevant = set(clustering.relevant.tolist())
        for (x, y), idx in zip(clustering.points, clustering.top.tolist(), strict=True):
            color = "red" if idx in relevant else "blue"
            ax.scatter([x], [y], c=color, s=40, zorder=3)
            ax.annotate(
                captions[idx] or "(no caption)",
                (x, y),
                textcoords="offset points",
                xytext=(5, 4),
                fontsize=8,
                color=color,
            )
    ax.scatter([1.0], [1.0], marker="+", c="black", s=80, zorder=2)
    ax.set_xlim(-0.1, 1.35)
    ax.set_ylim(-0.1, 1.15)
    ax.set_xlabel("inverted normalised caption loss")
    ax.set_ylabel("normalised METEOR(caption, query)")
    ax.set_title(title or "relevancy clustering (red: relevant, blue: irrelevant)")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}-", suffix=".png", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, format="png")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path
