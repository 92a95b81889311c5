"""Scoring trees over many episodes, by any registered evaluator.

The names below are loaded from their modules on first use, so that importing one part
of evobt.evaluate (a learning run needs only its batch scorers) does not import the rest.
"""

from __future__ import annotations

import importlib

_MODULES = {
    "Evaluation": "api",
    "Evaluator": "evaluators",
    "available_engines": "evaluators",
    "evaluate": "api",
    "evaluate_many": "api",
    "get_evaluator": "evaluators",
    "register_evaluator": "evaluators",
}

__all__ = sorted(_MODULES)


def __getattr__(name: str) -> object:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_MODULES[name]}"), name)
