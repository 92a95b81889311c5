"""The evaluator protocol and the registry of engines that implement it.

An evaluator scores one tree on a list of episode indices; episode ``k`` draws from the
random stream of ``(seed, k)`` whatever evaluator runs it. ``reference`` is the readable
Python engine; faster or external engines register themselves under their own names and
must agree with it (the differential tests check that).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Protocol

from evobt.errors import EvobtError
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.pickplace.episode import score_episode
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
        fitness: list[float] = []
        completed: list[bool] = []
        for episode in episodes:
            outcome = score_episode(
                tree, settings.scenario, settings.faults, settings.delta, RandomStream.for_episode(seed, episode)
            )
            fitness.append(outcome.fitness)
            completed.append(outcome.completed)
        return fitness, completed


_FACTORIES: dict[str, Callable[[], Evaluator]] = {"reference": ReferenceEvaluator}
_PREFERRED = ["fast", "reference"]


def register_evaluator(name: str, factory: Callable[[], Evaluator]) -> None:
    _FACTORIES[name] = factory


def available_engines() -> list[str]:
    return sorted(_FACTORIES)


def get_evaluator(name: str = "auto") -> Evaluator:
    """The evaluator called ``name``; ``auto`` is the fastest one installed."""
    if name == "auto":
        for candidate in _PREFERRED:
            if candidate in _FACTORIES:
                return _FACTORIES[candidate]()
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
