"""One run's batches of (tree, episode) requests, scored on many processes or a Ray cluster.

Episode ``k`` of a tree draws only from the stream of ``(seed, k)``, so it gives the
same outcome wherever it runs. :class:`WorkerScorer` therefore cuts a batch into pieces,
scores them on workers, and puts the results back in request order: the run gets the
numbers one process would give, bit for bit, for any number of workers and either
executor, and the search above never knows.

Sending costs a little (the requests out, the results back), so a batch too small to
pay for it is scored in the run's own process: the scorer keeps an estimate of the
seconds one episode takes and sends a batch only when it would take longer than
:data:`MIN_PARALLEL_SECONDS` in one process. The compiled evaluator of the paper's task
(a microsecond an episode) thus keeps its generations at home and starts workers only for
a batch that would take a second or more at home (:data:`START_WORTH_SECONDS`); a Python task's
run starts its workers at once and sends nearly every batch. The estimate
decides only where a batch runs, never what it gives.

The task reaches the workers pickled, or, when it cannot be pickled, by its name
(``module:NAME``), which every worker imports; a task that reaches no worker stops the
run with one line before any work. Workers that die are replaced and their piece is
scored again (:mod:`evobt.evaluate.local_pool`, :mod:`evobt.evaluate.ray_pool`).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.jobs import MIN_PIECE, MainScriptUnreachable, Pool, ScoringJob, Stream, deal
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer
from evobt.gp.config import EXECUTORS, LearnConfig
from evobt.tasks.base import Task
from evobt.tasks.registry import scenario_options

MIN_PARALLEL_SECONDS = 0.005
"""A batch goes to the workers only when one process would take longer than this."""
START_WORTH_SECONDS = {"local": 1.0, "ray": 5.0}
"""Workers not started yet start only for a batch that one process would take longer than
this for: starting them costs about that much (fresh interpreters loading the task; on Ray,
a local instance starting as well)."""
EXPENSIVE_EPISODE_S = 0.001
"""An episode that takes longer (or whose cost is not known yet) may travel alone in a piece."""
PIECES_PER_WORKER = 8
"""Pieces a batch is dealt into per worker, so that a slow piece does not keep the others idle."""


def available_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def home_only(executor: str, size: int) -> bool:
    """Whether every batch is the run's own process's: one local worker is the run's process itself."""
    return executor == "local" and size < 2


@dataclass
class Workers:
    """Which pool a run asked for; the pool itself is made when first needed, so a run whose
    batches all stay at home imports no process machinery."""

    job: ScoringJob
    size: int
    executor: str = "local"
    address: str = ""
    unusable: str = ""
    """Why the workers could not start when first asked to (then every batch stays at home)."""
    _pool: Pool | None = None

    @property
    def pool(self) -> Pool:
        if self._pool is None:
            self._pool = make_pool(self.job, self.size, self.executor, self.address)
        return self._pool

    @property
    def started(self) -> bool:
        return self._pool is not None and self._pool.started

    @property
    def home_only(self) -> bool:
        return home_only(self.executor, self.size)

    def start(self) -> bool:
        """Start the pool unless it is started or known to be unusable; whether it is started.

        A task that only the user's main script defines cannot reach the helpers without
        running that script again: the run then scores in its own process (giving what
        ``workers = 1`` gives) and one warning line says so. Any other failure stops the
        run, with the one line the pool gives."""
        if self.started:
            return True
        if self.unusable:
            return False
        try:
            self.pool.start()
        except MainScriptUnreachable as exc:
            self.give_up(str(exc))
            print(f"warning: {exc}; scoring in this process only", file=sys.stderr)
            return False
        return True

    def give_up(self, why: str) -> None:
        """Keep every batch at home from now on, and say ``why`` in the report."""
        self.unusable = why
        self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()

    def report(self) -> dict[str, Any]:
        report = {"executor": self.executor, "workers": self.size} if self._pool is None else self._pool.report()
        if self.unusable:
            report["unusable"] = self.unusable
        return report


@dataclass
class WorkerScorer:
    """A batch scorer of one run that sends its larger batches to a pool of workers."""

    local: BatchScorer
    stream: Stream
    """The fault level and seed of the episodes this scorer scores."""
    workers: Workers
    seconds_per_episode: float = 0.0
    """The estimate that decides where a batch runs (0: unknown yet, score at home)."""
    sent_batches: int = 0
    home_batches: int = 0
    _samples: list[float] = field(default_factory=list)

    @property
    def pool(self) -> Pool:
        return self.workers.pool

    def __call__(self, genomes: Sequence[Tree], episodes: Sequence[int]) -> tuple[list[float], list[bool]]:
        count = len(genomes)
        at_home = count * self.seconds_per_episode
        if (
            self.workers.home_only
            or count < 2
            or at_home < MIN_PARALLEL_SECONDS
            or (at_home < START_WORTH_SECONDS[self.workers.executor] and not self.workers.started)
            or self.workers.unusable
        ):
            started = time.perf_counter()
            fitness, completed = self.local(genomes, episodes)
            self._learn((time.perf_counter() - started) / max(count, 1))
            self.home_batches += 1
            return list(fitness), list(completed)
        if not self.workers.started:
            try:
                self.workers.start()
            except EvobtError as exc:  # this process can score it all: go on here, and say so in meta.json
                self.workers.give_up(str(exc))
            if not self.workers.started:
                return self(genomes, episodes)
        return self.send(genomes, episodes)

    def send(self, genomes: Sequence[Tree], episodes: Sequence[int]) -> tuple[list[float], list[bool]]:
        """Score on the workers, whatever the batch's size (at home if they cannot start)."""
        if not self.workers.start():  # a cluster's size is known once joined
            fitness_at_home, completed_at_home = self.local(genomes, episodes)
            return list(fitness_at_home), list(completed_at_home)
        count = len(genomes)
        started = time.perf_counter()
        pool = self.pool
        cheap = 0 < self.seconds_per_episode < EXPENSIVE_EPISODE_S
        shares = deal(count, pool.size * PIECES_PER_WORKER, MIN_PIECE if cheap else 1)
        pieces = [([genomes[k] for k in share], [episodes[k] for k in share]) for share in shares]
        results = pool.score(self.stream, pieces, self.local)
        self._learn((time.perf_counter() - started) * pool.size / max(count, 1))
        self.sent_batches += 1
        fitness: list[float] = [0.0] * count
        completed: list[bool] = [False] * count
        for share, (values, done) in zip(shares, results, strict=True):
            fitness[share.start :: share.step] = values
            completed[share.start :: share.step] = done
        return fitness, completed

    def _learn(self, seconds: float) -> None:
        """The median of the last few per-episode costs: a slow batch (a page fault, a
        busy machine) does not send the next ones away."""
        self._samples = [*self._samples[-4:], seconds]
        self.seconds_per_episode = sorted(self._samples)[len(self._samples) // 2]

    def report(self) -> dict[str, Any]:
        """Where the run's batches went, for ``meta.json``."""
        return {**self.workers.report(), "batches_sent": self.sent_batches, "batches_at_home": self.home_batches}

    def for_stream(self, stream: Stream, local: BatchScorer) -> WorkerScorer:
        """The same workers for other episodes (a run's fresh ones, another fault level)."""
        return WorkerScorer(local, stream, self.workers, self.seconds_per_episode)


def make_run_scorer(config: LearnConfig, task: Task, engine: str = "auto") -> BatchScorer:
    """The batch scorer of a run: its own process alone (``workers`` 1, or a machine of one
    core), or a :class:`WorkerScorer` over the pool the configuration asks for."""
    local = make_task_scorer(task, config.faults, config.seed, engine)
    workers = config.workers or available_cores()
    if home_only(config.executor, workers):
        return local
    job = ScoringJob.of(task, config.task, engine, scenario_options(config.scenario, config.delta))
    workers_of_run = Workers(job, workers, config.executor, config.ray_address)
    return WorkerScorer(local, (config.faults, config.seed), workers_of_run)


def make_pool(job: ScoringJob, workers: int, executor: str = "local", address: str = "") -> Pool:
    """``workers`` local processes, or Ray tasks on a local instance of ``workers`` CPUs or
    on the cluster at ``address``. Nothing starts until :meth:`Pool.start`."""
    if executor == "local":
        from evobt.evaluate.local_pool import LocalPool

        return LocalPool(job, workers)
    if executor == "ray":
        from evobt.evaluate.ray_pool import RayPool

        return RayPool(job, workers, address)
    raise EvobtError(f"unknown executor {executor!r}; known: {', '.join(EXECUTORS)}")
