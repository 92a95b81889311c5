"""Genetic programming for behavior trees: the paper's GP, the racing search, and their parts.

The names below are loaded from their modules on first use, so that importing one part
of evobt.gp (``import evobt`` imports :mod:`evobt.gp.compiled`) does not import the rest.
"""

from __future__ import annotations

import importlib

_MODULES = {
    "PRESETS": "config",
    "Conclusion": "search",
    "Evolution": "paper",
    "GenerationRecord": "search",
    "LearnConfig": "config",
    "Operators": "paper",
    "RacingSearch": "racing",
    "Search": "search",
    "SearchState": "search",
    "StructureChecker": "structure",
    "make_config": "config",
    "make_search": "searches",
}

__all__ = sorted(_MODULES)


def __getattr__(name: str) -> object:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(f"{__name__}.{_MODULES[name]}"), name)
