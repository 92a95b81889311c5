"""The evaluator protocol and the registry of engines that implement it.

An evaluator scores one tree on a list of episode indices; episode ``k`` draws from the
random stream of ``(seed, k)`` whatever evaluator runs it. ``reference`` is the readable
Python engine; faster or external engines register themselves under their own names and
must agree with it (the differential tests check that).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Sequence
from typing import Protocol

from evobt.errors import EvobtError
from evobt.genome.tokens import Tree
from evobt.tasks.pickplace.scoring import score_episodes
from evobt.tasks.pickplace.settings import PickPlaceSettings


class Evaluator(Protocol):
    name: str

    def score(
        self, tree: Tree, settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
    ) -> tuple[list[float], list[bool]]:
        """Fitness and completion of ``tree`` in each of ``episodes``."""
        ...


class ReferenceEvaluator:
    """The readable engine: node objects, behaviors and the state machine in Python."""

    name = "reference"

    def score(
        self, tree: Tree, settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
    ) -> tuple[list[float], list[bool]]:
        return score_episodes(tree, settings, seed, episodes)


_FACTORIES: dict[str, Callable[[], Evaluator]] = {"reference": ReferenceEvaluator}
_PREFERRED = ["fast", "reference"]
# Engines in other behavior-tree libraries: their module registers them on first use, so
# importing evobt never imports those optional packages.
_OPTIONAL_MODULES = {
    "btcpp": "evobt.interop.btcpp_engine",
    "pytrees": "evobt.interop.pytrees_engine",
    "pytrees-exact": "evobt.interop.pytrees_engine",
}


def register_evaluator(name: str, factory: Callable[[], Evaluator]) -> None:
    _FACTORIES[name] = factory


def available_engines() -> list[str]:
    return sorted(set(_FACTORIES) | set(_OPTIONAL_MODULES))


def _load_optional_engine(name: str) -> None:
    try:
        importlib.import_module(_OPTIONAL_MODULES[name])
    except ImportError as exc:
        raise EvobtError(f"engine {name!r} is not installed ({exc}); pip install 'evobt[interop]'") from None


def get_evaluator(name: str = "auto") -> Evaluator:
    """The evaluator called ``name``; ``auto`` is the fastest one installed."""
    if name == "auto":
        for candidate in _PREFERRED:
            if candidate in _FACTORIES:
                return _FACTORIES[candidate]()
    if name not in _FACTORIES and name in _OPTIONAL_MODULES:
        _load_optional_engine(name)
    try:
        return _FACTORIES[name]()
    except KeyError:
        raise EvobtError(f"unknown engine {name!r}; available: {', '.join(available_engines())}") from None


def _register_compiled_engine() -> None:
    """The compiled engine, when its extension was built (it is optional)."""
    try:
        from evobt.fast import FastEvaluator
    except ImportError:
        return
    register_evaluator("fast", FastEvaluator)


_register_compiled_engine()
