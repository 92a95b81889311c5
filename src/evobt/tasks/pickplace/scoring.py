"""Scoring one tree on a list of episodes, with any engine that can tick it in a world.

Cube layouts, the fitness and the per-episode random stream are always the reference's,
so when another engine (BehaviorTree.CPP, py_trees) plugs in its ``run``, any difference
in the scores comes from that engine's tick semantics and nothing else.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.pickplace.episode import WorldRunner, score_episode
from evobt.tasks.pickplace.settings import PickPlaceSettings


def score_episodes(
    tree: Tree,
    settings: PickPlaceSettings,
    seed: int,
    episodes: Sequence[int],
    run: WorldRunner | None = None,
) -> tuple[list[float], list[bool]]:
    """Fitness and completion of ``tree`` in each episode; ``run`` defaults to evobt's engine."""
    fitness: list[float] = []
    completed: list[bool] = []
    for episode in episodes:
        stream = RandomStream.for_episode(seed, episode)
        outcome = score_episode(tree, settings.scenario, settings.faults, settings.delta, stream, run)
        fitness.append(outcome.fitness)
        completed.append(outcome.completed)
    return fitness, completed
