"""Where ``evobt learn --init SOURCE`` finds the trees that join generation 0.

SOURCE is ``plan`` (the planner's tree for the run's task, faults and pool), one tree in
text or JSON form, a file of trees (one a line, text or JSON form; blank lines and ``#``
comment lines skipped), or a run folder: its last population
(:func:`evobt.learn.last_population`), best first, as many as the population has room
for beside the trees of the other sources. Those are chosen one by one and all count, so
more of them than the population holds is refused, while a folder offers whatever its run
happened to keep and gives what fits. Each tree is checked against the run's vocabulary
and pool as it is read, so a refusal names the source (and line) and the token.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from evobt.cli.tree_file import read_tree_lines
from evobt.errors import EvobtError, TreeError
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Vocabulary
from evobt.gp.config import LearnConfig
from evobt.gp.initial import initial_tree, planned_tree
from evobt.learn.population import last_population
from evobt.tasks.base import Task

PLAN = "plan"


@dataclass(frozen=True)
class _Source:
    """The trees of one SOURCE as (where, text), ``where`` prefixing a refusal. A run
    folder ``fills``: its trees, checked only when taken, take the room the other sources
    leave; the trees of those are checked text forms already."""

    trees: list[tuple[str, str]]
    fills: bool = False


def initial_trees(sources: Sequence[str], config: LearnConfig) -> list[str]:
    """The distinct text forms of the trees of ``sources``, in the order given (each where it first appears)."""
    task = config.load_task()
    found = [_read(source, config, task) for source in sources]
    given = {text for source in found if not source.fills for _, text in source.trees}
    room = config.population - len(given)
    chosen: dict[str, None] = {}
    for source in found:
        for where, text in source.trees:
            if not source.fills or text in given:
                chosen.setdefault(text)
            elif room > 0 and text not in chosen:
                chosen[_checked(where, text, task, config.pool)] = None
                room -= 1
    return list(chosen)


def _checked(where: str, text: str, task: Task, pool: str) -> str:
    try:
        return tree_to_text(initial_tree(text, task, pool))
    except TreeError as exc:
        raise TreeError(f"{where}{exc}") from None


def _read(source: str, config: LearnConfig, task: Task) -> _Source:
    if source == PLAN:
        try:
            planned = planned_tree(task, config.faults, config.pool, config.plan_alternatives, config.plan_repair,
                                   config.seed)
            lines = [("--init plan: ", tree_to_text(planned))]
        except EvobtError as exc:
            raise EvobtError(f"--init plan: {exc}") from None
    else:
        path = _existing(source)
        if path is not None and path.is_dir():
            trees = last_population(path)
            return _Source([(f"{path}, tree {index}: ", tree_to_text(tree)) for index, tree in enumerate(trees)], True)
        if path is not None:
            lines = read_tree_lines(path)
        elif _names_a_file(source, task.vocabulary):
            raise EvobtError(f"--init {source}: no such file or folder")
        else:
            lines = [("--init: ", source)]
    return _Source([(where, _checked(where, text, task, config.pool)) for where, text in lines])


def _existing(source: str) -> Path | None:
    """The file or folder ``source`` names, if there is one (a tree's text is seldom a path)."""
    if not source.strip():
        return None
    try:
        path = Path(source)
        return path if path.exists() else None
    except (OSError, ValueError):  # a name too long, or with a NUL: no path at all
        return None


def _names_a_file(source: str, vocabulary: Vocabulary) -> bool:
    """Whether ``source``, which exists nowhere, was meant as a path rather than a tree:
    one word, no JSON, not a token of the task, with a path's ``/`` or ``.`` in it."""
    words = source.split()
    return (
        len(words) == 1
        and not source.lstrip().startswith("[")
        and not vocabulary.knows(words[0])
        and any(mark in source for mark in ("/", "\\", "."))
    )
