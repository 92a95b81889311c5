"""Whether a best tree still carries what a reader would strike out, for a report.

Two checks on each run's best tree: does a control node have a single child, and does
an edit that only takes away (:func:`evobt.gp.racing.tidy.take_aways`: a leaf removed, a
one-child node replaced by its child) improve the tree beyond two standard errors of the
paired differences on many common fresh episodes (of the run's fresh seed)?
"""

from __future__ import annotations

from dataclasses import dataclass

from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer
from evobt.gp.racing.tidy import one_child_nodes, take_aways
from evobt.gp.structure import StructureChecker
from evobt.stats import mean_and_margin

Z = 2.0


@dataclass(frozen=True)
class Tidiness:
    one_child_nodes: int
    gaining_take_aways: int
    """Edits that only take away and gain beyond two standard errors."""

    @property
    def tidy(self) -> bool:
        return not self.one_child_nodes and not self.gaining_take_aways


def tidiness(tree: Tree, scorer: BatchScorer, checker: StructureChecker, episodes: int) -> Tidiness:
    options = [option.tree for option in take_aways(tree) if checker.is_valid(option.tree)]
    trees = [tree, *options]
    fitness, _ = scorer([candidate for candidate in trees for _ in range(episodes)], list(range(episodes)) * len(trees))
    base = fitness[:episodes]
    gaining = 0
    for index in range(1, len(trees)):
        values = fitness[index * episodes : (index + 1) * episodes]
        gain, margin = mean_and_margin([a - b for a, b in zip(values, base, strict=True)], z=Z)
        gaining += gain > margin
    return Tidiness(one_child_nodes(tree), gaining)
