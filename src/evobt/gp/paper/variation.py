"""Making the offspring of one generation: parent selection, crossover, mutation.

Crossover parents and mutation parents are chosen by tournament; crossover pairs up the
parents at random and swaps subtrees (``crossover_rounds`` times per parent set, two
offspring per pair); every mutation parent gives ``mutation_offspring`` mutants. An
offspring that copies an existing individual (a parent or an earlier offspring of the
same generation) is refused, so a population never holds two copies of one genome. With
``fresh_offspring`` (the default) every genome scored before is refused too: the search
spends its evaluations on genomes it has not seen (members of the population are still
re-evaluated by the 1/n² rule). Each refusal costs an attempt;
after :data:`MAX_ATTEMPTS` in a row the slot stays empty.

:class:`PythonVariation` is the readable definition. The compiled variation
(:mod:`evobt.fast.variation`, where built) gives the same offspring and leaves the random
stream in the same state; :func:`make_variation` prefers it. Setting the environment
variable ``EVOBT_VARIATION=python`` (or passing ``compiled=False``) selects the Python
definition whatever the configuration, for tests and for comparing the two (see
:mod:`evobt.gp.compiled`).
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from typing import Protocol

from evobt.genome.tokens import Tree
from evobt.gp.compiled import compiled_module
from evobt.gp.config import LearnConfig
from evobt.gp.paper.operators import ADD, CHANGE, DELETE, Operators
from evobt.gp.paper.selection import tournament
from evobt.rng import RandomStream

MAX_ATTEMPTS = 100

Tournament = Callable[[Sequence[float], int, RandomStream], list[int]]


class Variation(Protocol):
    def offspring(
        self, population: list[Tree], fitness: list[float], rng: RandomStream, scored: Collection[Tree] | None
    ) -> tuple[list[Tree], list[Tree]]:
        """(crossover children, mutation children); ``scored``: genomes to refuse too."""
        ...


class _Refused:
    """The genomes an offspring may not be: those present, and those scored if given."""

    def __init__(self, present: set[Tree], scored: Collection[Tree] | None) -> None:
        self.present = present
        self.scored = scored

    def __contains__(self, tree: Tree) -> bool:
        return tree in self.present or (self.scored is not None and tree in self.scored)

    def add(self, tree: Tree) -> None:
        self.present.add(tree)


def make_operators(config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...],
                   rng: RandomStream) -> Operators:
    return Operators(
        conditions,
        actions,
        rng,
        control_probability=config.control_probability,
        condition_probability=config.condition_probability,
    )


class PythonVariation:
    """The offspring rules above, in Python."""

    def __init__(self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...]) -> None:
        self.config = config
        self.operators = make_operators(config, conditions, actions, RandomStream(0))
        self._change_below = config.p_change
        self._add_below = config.p_change + config.p_add

    def offspring(
        self, population: list[Tree], fitness: list[float], rng: RandomStream, scored: Collection[Tree] | None
    ) -> tuple[list[Tree], list[Tree]]:
        self.operators.rng = rng
        refused = _Refused(set(population), scored)
        crossover_children = self._crossover(population, fitness, rng, refused)
        mutation_children = self._mutate(population, fitness, rng, refused)
        return crossover_children, mutation_children

    def _crossover(
        self, population: list[Tree], fitness: list[float], rng: RandomStream, existing: _Refused
    ) -> list[Tree]:
        count = self.config.crossover_parents
        if count < 2:
            return []
        parents = tournament(fitness, count, rng)
        children: list[Tree] = []
        for _ in range(self.config.crossover_rounds):
            unused = list(parents)
            attempts = 0
            while len(unused) >= 2 and attempts < MAX_ATTEMPTS:
                first, second = rng.two_distinct(len(unused))
                pair = self.operators.crossover(population[unused[first]], population[unused[second]])
                if pair is None or pair[0] in existing or pair[1] in existing or pair[0] == pair[1]:
                    attempts += 1
                    continue
                children.extend(pair)
                existing.add(pair[0])
                existing.add(pair[1])
                for position in sorted((first, second), reverse=True):
                    unused.pop(position)
                attempts = 0
        return children

    def _mutate(
        self, population: list[Tree], fitness: list[float], rng: RandomStream, existing: _Refused
    ) -> list[Tree]:
        count = self.config.mutation_parents
        if count < 1:
            return []
        parents = tournament(fitness, count, rng)
        children: list[Tree] = []
        for parent in parents:
            for _ in range(self.config.mutation_offspring):
                for _ in range(MAX_ATTEMPTS):
                    kind = self._mutation_kind(rng.random())
                    child = self.operators.mutate(population[parent], kind)
                    if child is not None and child not in existing:
                        children.append(child)
                        existing.add(child)
                        break
        return children

    def _mutation_kind(self, draw: float) -> str:
        if draw < self._change_below:
            return CHANGE
        return ADD if draw < self._add_below else DELETE


def make_variation(
    config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...], compiled: bool | None = None
) -> Variation:
    """The compiled variation where it is built, else :class:`PythonVariation`.

    ``compiled=False`` (or the environment variable ``EVOBT_VARIATION=python`` when
    ``compiled`` is None) asks for the Python definition; ``compiled=True`` requires the
    compiled one and raises :class:`ImportError` without it (:mod:`evobt.gp.compiled`).
    """
    fast = compiled_module(compiled)
    if fast is None:
        return PythonVariation(config, conditions, actions)
    return fast.CompiledVariation(config, conditions, actions)


def make_tournament(compiled: bool | None = None) -> Tournament:
    """:func:`~evobt.gp.paper.selection.tournament`, compiled where built (same winners, same draws).

    The choice follows the same rules as :func:`make_variation`.
    """
    fast = compiled_module(compiled)
    return tournament if fast is None else fast.tournament
