"""How the GP gets fitness: a batch scorer of (genome, episode) pairs, for any task.

The paper's task goes through the evaluator registry (the compiled engine when built);
any other task is scored episode by episode through its own ``score_episode``. The GP
only sees the :data:`~evobt.gp.cache.BatchScorer` made here, so it never picks engines.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.errors import EvobtError
from evobt.evaluate.evaluators import Evaluator, get_evaluator
from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer
from evobt.gp.stepping_stones import WATCHED_ENGINE, watched_scorer
from evobt.rng import RandomStream
from evobt.tasks.base import SimulatorTask, Task
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.task import PickPlaceTask


def make_task_scorer(task: Task, faults: str, seed: int, engine: str | Evaluator = "auto") -> BatchScorer:
    """A batch scorer for ``task`` at fault level ``faults``: episode ``k`` draws from ``(seed, k)``."""
    if engine == WATCHED_ENGINE:  # the stepping stones' episodes
        if not isinstance(task, SimulatorTask):
            raise EvobtError(f"task {type(task).__name__} plays no episodes of its own, so they cannot be watched")
        return watched_scorer(task, faults, seed)
    if isinstance(task, PickPlaceTask):
        return make_scorer(task.settings(faults), seed, engine)

    def score_task(genomes: Sequence[Tree], episodes: Sequence[int]) -> tuple[Sequence[float], Sequence[bool]]:
        fitness: list[float] = []
        completed: list[bool] = []
        for genome, episode in zip(genomes, episodes, strict=True):
            outcome = task.score_episode(genome, faults, RandomStream.for_episode(seed, episode))
            fitness.append(float(outcome.fitness))
            completed.append(bool(outcome.completed))
        return fitness, completed

    return score_task


def make_scorer(settings: PickPlaceSettings, seed: int, engine: str | Evaluator = "auto") -> BatchScorer:
    """A batch scorer for one run: episode ``k`` of a genome is episode ``k`` of ``seed``.

    Evaluators with a ``score_batch`` method score the whole batch in one call; others
    are asked tree by tree.
    """
    evaluator = get_evaluator(engine) if isinstance(engine, str) else engine
    batch = getattr(evaluator, "score_batch", None)
    if batch is not None:

        def score_all(genomes: Sequence[Tree], episodes: Sequence[int]) -> tuple[Sequence[float], Sequence[bool]]:
            return batch(genomes, settings, seed, episodes)

        return score_all

    def score_each(genomes: Sequence[Tree], episodes: Sequence[int]) -> tuple[Sequence[float], Sequence[bool]]:
        fitness: list[float] = []
        completed: list[bool] = []
        for genome, episode in zip(genomes, episodes, strict=True):
            values, done = evaluator.score(genome, settings, seed, [episode])
            fitness.append(values[0])
            completed.append(done[0])
        return fitness, completed

    return score_each
