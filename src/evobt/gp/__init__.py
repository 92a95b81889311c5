"""The paper's genetic programming: operators, selection, fitness cache, generation loop."""

from evobt.gp.config import PRESETS, LearnConfig, make_config
from evobt.gp.loop import Evolution, EvolutionState, GenerationRecord
from evobt.gp.operators import Operators
from evobt.gp.structure import StructureChecker

__all__ = [
    "PRESETS",
    "Evolution",
    "EvolutionState",
    "GenerationRecord",
    "LearnConfig",
    "Operators",
    "StructureChecker",
    "make_config",
]
