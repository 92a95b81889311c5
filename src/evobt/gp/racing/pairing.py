"""Paired races: a tree's first episodes judged against a reference tree's on the same ones.

Every tree meets the same episodes in the same order (common random numbers), but a
newcomer has met only the first few and a member of an island the first hundred. Where
episodes differ much in what they give (one item to fetch, or three), the first few may
be easy ones: every newcomer's mean is then high by the same amount, newcomers push out
the trees with long records, and no tree lives long enough to finish its race. (On the
``restock`` chore, seed 1, the first five episodes give the hand-written tree 52.8 where
400 give 47.7; no island member reached 200 episodes in 200 generations.)

The correction is the reference tree's: a tree that has met the first ``n`` episodes is
judged by its mean less the reference's mean on those ``n``, plus the reference's mean
on the whole race, where that lowers it; it never raises a mean. The reference is the
hall of fame's leader, played on the whole race whenever the leader changes, and before
the hall holds a tree, generation 0's best (on ``dishes`` seed 6 no tree settled in 220
generations: each new one's five easy episodes beat every member's harder later ones). A
tree that met as many episodes as the race has is judged by its own mean.

Only lowered, because the correction fits trees that meet the episodes as the reference
does, and a tree that does nothing meets every episode alike: where the reference found
its first episodes hard, raising every newcomer's mean raised the do-nothing trees above
the trees that work (``dishes`` seed 6: the hall, then the islands, filled with one-leaf
trees of -1 while a tree of 39.4 was racing). Lowered only, a newcomer still has to beat
a tree with a long record by more than its luck explains, as in every race.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from evobt.genome.tokens import Tree


@dataclass
class Baseline:
    """The reference tree and its fitness on each episode of the race, in order."""

    tree: Tree
    values: list[float]
    _offsets: list[float] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        whole = math.fsum(self.values) / len(self.values)
        running, offsets = 0.0, [0.0]
        for count, value in enumerate(self.values, start=1):
            running += value
            offsets.append(running / count - whole)
        self._offsets = offsets

    def offset(self, count: int) -> float:
        """How much easier the first ``count`` episodes were than the whole race, for the reference."""
        return self._offsets[min(count, len(self.values))]

    def to_dict(self) -> dict[str, Any]:
        return {"tree": list(self.tree), "values": self.values}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> Baseline | None:
        if not data:
            return None
        return cls(tuple(data["tree"]), [float(value) for value in data["values"]])
