"""Recorded detailed episodes, played in this process or on worker processes.

Episode ``k`` of a fit draws from the stream of ``(seed, k)`` whichever process plays it,
and the logs come back in the order asked, so a fit is the same for any number of workers.
Workers are fresh interpreters (``spawn``) that load the task by name; the user's main
script is kept out of them, as for a run's scoring workers.
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.main_script import main_for_helpers
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.base import Task
from evobt.tasks.fitted.model import TaskShape
from evobt.tasks.fitted.record import EpisodeLog
from evobt.tasks.registry import load_task


@dataclass(frozen=True)
class DetailedTask:
    """A detailed task by name, so that worker processes can load it."""

    spec: str
    options: dict[str, Any] = field(default_factory=dict)

    def load(self) -> Task:
        task = load_task(self.spec, **self.options)
        if not callable(getattr(task, "record_episode", None)) or not callable(getattr(task, "model_shape", None)):
            raise EvobtError(
                f"task {self.spec!r} cannot be fitted: it has no record_episode and model_shape (docs/model.md)"
            )
        return task

    def shape(self, faults: str) -> TaskShape:
        return self.load().model_shape(faults)  # type: ignore[attr-defined]


_worker_task: Any = None


def _start_worker(detailed: DetailedTask) -> None:
    global _worker_task
    _worker_task = detailed.load()


def _play_one(job: tuple[Tree, str, int, int]) -> dict[str, Any]:
    tree, faults, seed, episode = job
    return _worker_task.record_episode(tree, faults, RandomStream.for_episode(seed, episode)).as_data()


def record_episodes(detailed: DetailedTask, faults: str, jobs: Sequence[tuple[Tree, int]], seed: int,
                    workers: int = 1) -> list[EpisodeLog]:
    """One recorded episode per (tree, episode index), in that order."""
    work = [(tree, faults, seed, episode) for tree, episode in jobs]
    if workers <= 1 or len(work) <= 1:
        _start_worker(detailed)
        return [EpisodeLog.from_data(_play_one(job)) for job in work]
    context = multiprocessing.get_context("spawn")
    with main_for_helpers(False), ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_start_worker, initargs=(detailed,)
    ) as pool:
        return [EpisodeLog.from_data(data) for data in pool.map(_play_one, work)]
