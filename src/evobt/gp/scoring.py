"""How the GP asks an evaluator for fitness: a batch of (genome, episode) pairs."""

from __future__ import annotations

from collections.abc import Sequence

from evobt.evaluate.evaluators import Evaluator, get_evaluator
from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer
from evobt.tasks.pickplace.settings import PickPlaceSettings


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
