"""Initial trees: trees that join generation 0 of a run, random trees filling the rest.

They are held to the rules learning keeps (well-formed, the structural rules, every leaf
in the run's pool), so a search never holds a tree it could not have bred. A tree is
kept once, in the order first given, and as its text form, which is what ``config.toml``
records.
"""

from __future__ import annotations

from evobt.errors import EvobtError, TreeError
from evobt.genome.forms import read_valid_tree, tree_to_text
from evobt.genome.tokens import Tree
from evobt.tasks.base import Task


def initial_tree(text: str, task: Task, pool: str) -> Tree:
    """The tree of ``text`` (text or JSON form), refused in one line if a run with ``pool`` could not hold it."""
    return read_valid_tree(text, task.vocabulary, task.pools[pool].leaves)


def initial_tree_texts(values: object, task: Task, pool: str, population: int) -> tuple[str, ...]:
    """The distinct text forms of ``values``, each checked by :func:`initial_tree`; at most ``population``."""
    if isinstance(values, str) or not isinstance(values, (list, tuple)):
        raise EvobtError("initial_trees must be a list of trees in text or JSON form")
    texts: dict[str, None] = {}
    for index, value in enumerate(values):
        if not isinstance(value, str):
            raise EvobtError(f"initial_trees[{index}] must be a tree in text or JSON form, not {type(value).__name__}")
        try:
            texts.setdefault(tree_to_text(initial_tree(value, task, pool)))
        except TreeError as exc:
            raise TreeError(f"initial_trees[{index}]: {exc}") from None
    if len(texts) > population:
        raise EvobtError(f"{len(texts)} initial trees, but the population holds {population}")
    return tuple(texts)


def planned_tree(task: Task, faults: str, pool: str, alternatives: bool, repair: bool = False, seed: int = 0) -> Tree:
    """The planner's tree for a run's task, fault level and pool (``--init plan``);
    ``alternatives``, and ``repair`` on sampled episodes drawn from the run's ``seed``: see
    :func:`evobt.plan.make_plan`."""
    from evobt.plan import make_plan  # the planner simulates episodes: only runs that start from a plan load it

    return make_plan(task, faults=faults, pool=pool, alternatives=alternatives, repair=repair, seed=seed).tree
