"""Genetic programming for behavior trees: the paper's GP, the racing search, and their parts."""

from evobt.gp.config import PRESETS, LearnConfig, make_config
from evobt.gp.paper import Evolution, Operators
from evobt.gp.racing import RacingSearch
from evobt.gp.search import Conclusion, GenerationRecord, Search, SearchState
from evobt.gp.searches import make_search
from evobt.gp.structure import StructureChecker

__all__ = [
    "PRESETS",
    "Conclusion",
    "Evolution",
    "GenerationRecord",
    "LearnConfig",
    "Operators",
    "RacingSearch",
    "Search",
    "SearchState",
    "StructureChecker",
    "make_config",
    "make_search",
]
