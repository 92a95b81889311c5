"""The racing search's populations: islands, the archipelago they form, how an island
chooses its survivors, how islands trade their best, and what counts as progress.

An island keeps, besides its trees, its selection scores and the best settled mean it has
reached, with the generation it last improved; a restart rule reads those. The
archipelago adds the hall of fame (the best distinct settled trees of the whole run) and
the count of restarts. Both go into checkpoints as plain data.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from evobt.genome.tokens import Tree
from evobt.gp.paper.selection import elites
from evobt.gp.racing.stopping import IMPROVEMENT, Record
from evobt.rng import RandomStream

Tournament = Callable[[list[float], int, RandomStream], list[int]]


@dataclass
class Island:
    """One population with its selection scores (:func:`evobt.gp.racing.races.Races.scores`), its best
    settled mean so far (``-inf`` before any tree settles), and when that last improved."""

    trees: list[Tree]
    fitness: list[float]
    best: float
    improved: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "trees": [list(tree) for tree in self.trees],
            "fitness": self.fitness,
            "best": None if self.best == -math.inf else self.best,
            "improved": self.improved,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Island:
        return cls(
            [tuple(tree) for tree in data["trees"]],
            [float(value) for value in data["fitness"]],
            -math.inf if data["best"] is None else float(data["best"]),
            int(data["improved"]),
        )


@dataclass
class Archipelago:
    """The racing search's own state: its islands, the hall of fame, restarts so far, and
    the record its stopping rule watches (:mod:`evobt.gp.racing.stopping`)."""

    islands: list[Island]
    hall: list[Tree]
    restarts: int
    record: Record = field(default_factory=Record)


def gains(value: float, best: float) -> bool:
    """Whether ``value`` beats ``best`` by the relative margin that counts as progress."""
    return value > best + IMPROVEMENT * abs(best) if best != -math.inf else value > best


def select_survivors(
    island: Island, brood: list[Tree], brood_fitness: list[float], population: int, n_elites: int,
    tournament: Tournament, rng: RandomStream,
) -> None:
    """The paper's survivor rule: elites, then a tournament over parents and offspring,
    down to ``population`` trees."""
    selectable = island.trees + brood
    selectable_fitness = island.fitness + brood_fitness
    chosen = elites(selectable_fitness, n_elites)
    elite = set(chosen)
    rest = [index for index in range(len(selectable)) if index not in elite]
    winners = tournament([selectable_fitness[index] for index in rest], population - len(chosen), rng)
    chosen += [rest[index] for index in winners]
    island.trees = [selectable[index] for index in chosen]
    island.fitness = [selectable_fitness[index] for index in chosen]


def migrate(world: Archipelago) -> None:
    """Each island's best replaces the worst member of the next island (if not there)."""
    bests = [island.trees[elites(island.fitness, 1)[0]] for island in world.islands]
    fitness = [max(island.fitness) for island in world.islands]
    for source, (tree, value) in enumerate(zip(bests, fitness, strict=True)):
        target = world.islands[(source + 1) % len(world.islands)]
        if tree in target.trees:
            continue
        worst = min(range(len(target.fitness)), key=target.fitness.__getitem__)
        target.trees[worst] = tree
        target.fitness[worst] = value
