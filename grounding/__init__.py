"""Image + depth + text in, ranked objects out: proposals, two networks, training, evaluation.

    from grounding import Grounder, load_frame
    grounder = Grounder()                          # the shipped weights, built once
    grounder.load(load_frame("scene/"))            # proposals, features, captions (once)
    result = grounder.query("the red cup left of the bowl")    # a GroundingResult
    if result.target is not None:                  # None when nothing fits (result.fit)
        print(grounder.ask(result.target.index).text)   # "Do you mean the red cup ...?"

This is the package's public face; the rest of the house imports from here. The names load on
first use, so that what only checks input (`check_query`, `check_weights`, `GroundingError`)
stays free of torch. Training and the Table I evaluation are tools of their own, imported as
`grounding.train`, `grounding.evaluate` (Table I), `grounding.calibration` and `grounding.probes`.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "box_iou": "grounding.boxes",
    "Models": "grounding.build",
    "build_models": "grounding.build",
    "COMBINES": "grounding.config",
    "DEFAULT_WEIGHTS": "grounding.config",
    "EVAL_SPLITS": "grounding.config",
    "check_combine": "grounding.config",
    "GroundingError": "grounding.errors",
    "Frame": "grounding.frame",
    "load_frame": "grounding.frame",
    "Grounder": "grounding.grounder",
    "GrounderConfig": "grounding.grounder",
    "PerceptionConfig": "grounding.perception",
    "Proposal": "grounding.perception",
    "propose": "grounding.perception",
    "propose_with_stats": "grounding.perception",
    "plot_clustering": "grounding.plot",
    "Question": "grounding.questions",
    "describe": "grounding.questions",
    "Candidate": "grounding.result",
    "Fit": "grounding.result",
    "GroundingResult": "grounding.result",
    "place_json": "grounding.result",
    "CATEGORY_NAMES": "grounding.text",
    "check_length": "grounding.text",
    "check_query": "grounding.text",
    "clean_text": "grounding.text",
    "tokenize": "grounding.text",
    "check_weights": "grounding.weights_file",
}
__all__ = [
    "box_iou",
    "build_models",
    "Candidate",
    "CATEGORY_NAMES",
    "check_combine",
    "check_length",
    "check_query",
    "check_weights",
    "clean_text",
    "COMBINES",
    "DEFAULT_WEIGHTS",
    "describe",
    "EVAL_SPLITS",
    "Fit",
    "Frame",
    "Grounder",
    "GrounderConfig",
    "GroundingError",
    "GroundingResult",
    "load_frame",
    "Models",
    "PerceptionConfig",
    "place_json",
    "plot_clustering",
    "Proposal",
    "propose",
    "propose_with_stats",
    "Question",
    "tokenize",
]

if TYPE_CHECKING:
    from grounding.boxes import box_iou
    from grounding.build import Models, build_models
    from grounding.config import COMBINES, DEFAULT_WEIGHTS, EVAL_SPLITS, check_combine
    from grounding.errors import GroundingError
    from grounding.frame import Frame, load_frame
    from grounding.grounder import Grounder, GrounderConfig
    from grounding.perception import PerceptionConfig, Proposal, propose, propose_with_stats
    from grounding.plot import plot_clustering
    from grounding.questions import Question, describe
    from grounding.result import Candidate, Fit, GroundingResult, place_json
    from grounding.text import CATEGORY_NAMES, check_length, check_query, clean_text, tokenize
    from grounding.weights_file import check_weights


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'grounding' has no attribute {name!r}")
    return getattr(importlib.import_module(_EXPORTS[name]), name)
