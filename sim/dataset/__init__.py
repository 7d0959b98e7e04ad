"""The data-set generator: rendered scenes with referring expressions, in RefCOCO's layout."""

from sim.dataset.generate import DatasetConfig, DatasetSummary, generate_dataset
from sim.dataset.meaning import Meaning, resolve

__all__ = ["DatasetConfig", "DatasetSummary", "Meaning", "generate_dataset", "resolve"]
