"""The racing search's newcomers: graft offspring and random trees, never a genome scored before.

Both are loops of retries around one random operator (:func:`evobt.gp.racing.grafting.graft`,
:meth:`evobt.gp.paper.operators.Operators.random_tree`) that refuse the genomes a search
already holds or has scored; in a converged run most draws are refused, so the loops
are hot. :class:`PythonNewcomers` is the readable definition; the compiled newcomers
(:mod:`evobt.fast.variation`, where built) give the same trees and leave the random
stream in the same state, and :func:`make_newcomers` prefers them, with the same switch
as :func:`evobt.gp.paper.variation.make_variation`.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence
from typing import Protocol

from evobt.genome.tokens import Tree
from evobt.gp.compiled import compiled_module
from evobt.gp.config import LearnConfig
from evobt.gp.paper.selection import tournament
from evobt.gp.paper.variation import MAX_ATTEMPTS, make_operators
from evobt.gp.racing.grafting import graft
from evobt.rng import RandomStream


class Newcomers(Protocol):
    def grafts(
        self,
        population: list[Tree],
        fitness: Sequence[float],
        count: int,
        brood: list[Tree],
        rng: RandomStream,
        scored: Collection[Tree],
    ) -> list[Tree]:
        """Graft children of ``count`` tournament-chosen parents, none in ``population``, ``brood`` or ``scored``."""
        ...

    def random_trees(
        self, initial: Sequence[Tree], total: int, length: int, rng: RandomStream, scored: Collection[Tree]
    ) -> list[Tree]:
        """``initial``, then distinct random trees of ``length`` nodes never scored, up to ``total``."""
        ...


class PythonNewcomers:
    """The newcomers' loops, in Python."""

    def __init__(self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...]) -> None:
        self.operators = make_operators(config, conditions, actions, RandomStream(0))

    def grafts(
        self,
        population: list[Tree],
        fitness: Sequence[float],
        count: int,
        brood: list[Tree],
        rng: RandomStream,
        scored: Collection[Tree],
    ) -> list[Tree]:
        """A parent whose :data:`MAX_ATTEMPTS` grafts in a row are all refused gives no child."""
        if not count:
            return []
        self.operators.rng = rng
        present = set(population) | set(brood)
        children = []
        for parent in tournament(fitness, count, rng):
            for _ in range(MAX_ATTEMPTS):
                child = graft(self.operators, population[parent])
                if child is not None and child not in present and child not in scored:
                    children.append(child)
                    present.add(child)
                    break
        return children

    def random_trees(
        self, initial: Sequence[Tree], total: int, length: int, rng: RandomStream, scored: Collection[Tree]
    ) -> list[Tree]:
        """A tree drawn :data:`MAX_ATTEMPTS` times without a fresh one keeps its last draw."""
        self.operators.rng = rng
        trees = list(initial)
        chosen = set(trees)
        for _ in range(total - len(trees)):
            for _ in range(MAX_ATTEMPTS):
                tree = self.operators.random_tree(length)
                if tree not in chosen and tree not in scored:
                    break
            chosen.add(tree)
            trees.append(tree)
        return trees


def make_newcomers(
    config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...], compiled: bool | None = None
) -> Newcomers:
    """The compiled newcomers where built, else :class:`PythonNewcomers` (see :func:`compiled_module`)."""
    fast = compiled_module(compiled)
    if fast is None:
        return PythonNewcomers(config, conditions, actions)
    return fast.CompiledNewcomers(config, conditions, actions)
