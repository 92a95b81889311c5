"""How the planner plays sampled episodes: a task's own ``score_episode``, or a faster
scorer that ``import evobt`` hands it (the evaluator registry, with the paper's task
compiled), since :mod:`evobt.plan` sits below the evaluators and cannot import them.

This module imports nothing heavy, so that ``import evobt`` stays cheap; the scorer it is
handed is a loader that imports the evaluators when the planner first plays an episode.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

BatchScorer = Callable[[Sequence[tuple[str, ...]], Sequence[int]], tuple[Sequence[float], Sequence[bool]]]
"""Scores (tree, episode) pairs, episode ``k`` drawing from the stream of ``(seed, k)``."""

_scorers: list[Callable[[Any, str, int], BatchScorer]] = []


def register_scorer(make_scorer: Callable[[Any, str, int], BatchScorer]) -> None:
    """Play sampled episodes with ``make_scorer(task, faults, seed)`` instead of each task's
    ``score_episode``. It must give the same outcomes."""
    _scorers[:] = [make_scorer]


def episode_scorer(task: Any, faults: str, seed: int) -> BatchScorer:
    """The registered scorer for ``task`` at ``faults``, else one over its ``score_episode``."""
    if _scorers:
        return _scorers[0](task, faults, seed)
    from evobt.rng import RandomStream

    def score(trees: Sequence[tuple[str, ...]], episodes: Sequence[int]) -> tuple[list[float], list[bool]]:
        outcomes = [task.score_episode(tree, faults, RandomStream.for_episode(seed, k))
                    for tree, k in zip(trees, episodes, strict=True)]
        return [float(outcome.fitness) for outcome in outcomes], [bool(outcome.completed) for outcome in outcomes]

    return score
