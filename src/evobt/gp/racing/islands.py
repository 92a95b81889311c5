"""The racing search's populations: islands, the archipelago they form, and what counts as progress.

An island keeps, besides its trees, its selection scores and the best settled mean it has
reached, with the generation it last improved; a restart rule reads those. The
archipelago adds the hall of fame (the best distinct settled trees of the whole run) and
the count of restarts. Both go into checkpoints as plain data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from evobt.genome.tokens import Tree
from evobt.gp.racing.stopping import IMPROVEMENT, Record


@dataclass
class Island:
    """One population with its selection scores (:meth:`RacingSearch._scores`), its best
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
