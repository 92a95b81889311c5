"""Scoring trees over many episodes, by any registered evaluator."""

from evobt.evaluate.api import Evaluation, evaluate, evaluate_many
from evobt.evaluate.evaluators import Evaluator, available_engines, get_evaluator, register_evaluator

__all__ = [
    "Evaluation",
    "Evaluator",
    "available_engines",
    "evaluate",
    "evaluate_many",
    "get_evaluator",
    "register_evaluator",
]
