"""The data-set generator: rendered scenes with referring expressions, in RefCOCO's layout."""

from sim.dataset.expressions import GENERATOR_VERSION
from sim.dataset.generate import DatasetConfig, DatasetSummary, generate_dataset
from sim.dataset.meaning import Meaning, resolve

__all__ = [
    "GENERATOR_VERSION",
    "DatasetConfig",
    "DatasetSummary",
    "Meaning",
    "generate_dataset",
    "resolve",
]
