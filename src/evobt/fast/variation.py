"""The compiled variation: :class:`~evobt.gp.paper.variation.PythonVariation`'s offspring, and the
racing search's newcomers (:class:`~evobt.gp.racing.newcomers.PythonNewcomers`), in C.

Same population, fitness, random stream and ``scored`` mapping give the same crossover
and mutation children, in the same order, and leave the stream in the same state (the
differential tests compare them). Trees are worked on as one byte per token of the
pool, and only candidates that pass every other check are looked up in ``scored``.
Genomes found there are remembered for as long as the same mapping is passed and has
not shrunk, so between calls a ``scored`` mapping may gain genomes but not lose them (the
fitness cache's counts only grow); pass a new mapping object otherwise.
A population holding a tree that is not a well-formed tree of the pool's tokens (never
the case in a run, whose trees all come from the operators) is handed to the Python
definition. Importing this module raises :class:`ImportError` when the extension was not
built, or was built from older source than the ``_variation.c`` beside it; once
imported, it registers itself with :mod:`evobt.gp.compiled`, which the GP asks.
"""

from __future__ import annotations

import hashlib
import sys
from collections.abc import Collection, Sequence
from pathlib import Path

from evobt.fast import _variation as _c
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree
from evobt.gp.compiled import register_compiled
from evobt.gp.config import LearnConfig
from evobt.gp.paper.operators import Operators
from evobt.gp.paper.variation import MAX_ATTEMPTS, PythonVariation
from evobt.gp.racing.grafting import MAX_GRAFT
from evobt.gp.racing.newcomers import PythonNewcomers
from evobt.rng import RandomStream


def _check_build() -> None:
    """An extension built from other source than the ``_variation.c`` beside it (a stale build) is not used."""
    source = Path(__file__).with_name("_variation.c")
    built_from = getattr(_c, "SOURCE_SHA256", None)
    if built_from is None or (source.exists() and hashlib.sha256(source.read_bytes()).hexdigest() != built_from):
        raise ImportError("the compiled variation was built from older source; rebuild it with `make install`")


_check_build()

tournament = _c.tournament
"""The knockout tournament of :func:`evobt.gp.paper.selection.tournament`, compiled: same winners, same draws."""
request_all = _c.request_all
"""``request_all(counts, sums, pending, genomes, rng, reevaluate)``: the loop of
:meth:`evobt.gp.cache.FitnessCache.request_all` on the cache's dicts and pending list."""
request_up_to = _c.request_up_to
"""``request_up_to(counts, sums, ranges, genomes, evaluations)``: the loop of
:meth:`evobt.gp.cache.FitnessCache.request_up_to` on the cache's dicts and ranges."""
add_ranges = _c.add_ranges
"""``add_ranges(sums, squares, ranges, fitness, position)``: the sums that
:meth:`evobt.gp.cache.FitnessCache.resolve` adds up over its ranges, in the same order."""


def _compiled(config: LearnConfig, operators: Operators) -> _c.Variation:
    """The C object of one configuration's operators (its pool, probabilities and counts)."""
    tokens = (SEQUENCE, FALLBACK, UP, *operators.conditions, *operators.actions)
    return _c.Variation(
        tokens,
        len(operators.conditions),
        operators.control_probability,
        operators.condition_probability,
        config.p_change,
        config.p_change + config.p_add,
        config.crossover_parents,
        config.crossover_rounds,
        config.mutation_parents,
        config.mutation_offspring,
        MAX_ATTEMPTS,
    )


class CompiledVariation:
    """The offspring rules of :mod:`evobt.gp.paper.variation`, compiled."""

    def __init__(self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...]) -> None:
        self._python = PythonVariation(config, conditions, actions)
        self._c = _compiled(config, self._python.operators)

    def offspring(
        self, population: list[Tree], fitness: Sequence[float], rng: RandomStream, scored: Collection[Tree] | None
    ) -> tuple[list[Tree], list[Tree]]:
        made = self._c.offspring(population if type(population) is list else list(population), fitness, rng, scored)
        if made is None:
            return self._python.offspring(population, list(fitness), rng, scored)
        return made


class CompiledNewcomers:
    """The racing search's newcomers (:mod:`evobt.gp.racing.newcomers`), compiled."""

    def __init__(self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...]) -> None:
        self._python = PythonNewcomers(config, conditions, actions)
        self._c = _compiled(config, self._python.operators)

    def grafts(
        self,
        population: list[Tree],
        fitness: Sequence[float],
        count: int,
        brood: list[Tree],
        rng: RandomStream,
        scored: Collection[Tree],
    ) -> list[Tree]:
        if not count:
            return []
        made = self._c.grafts(list(population), fitness, count, list(brood), rng, scored, MAX_GRAFT)
        if made is None:
            return self._python.grafts(population, fitness, count, brood, rng, scored)
        return made

    def random_trees(
        self, initial: Sequence[Tree], total: int, length: int, rng: RandomStream, scored: Collection[Tree]
    ) -> list[Tree]:
        made = self._c.random_trees(list(initial), total, length, rng, scored)
        if made is None:
            return self._python.random_trees(initial, total, length, rng, scored)
        return made


register_compiled(sys.modules[__name__])
