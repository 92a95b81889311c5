"""A run's best tree in a detailed simulator too, for an experiment's report.

Each run's best tree is played in the detailed simulator (``Comparison.detailed``, such as
MuJoCo) on episodes of the run's fresh seed, at the levels a confirmation checks
(without faults, and at the run's level), and set against its success in the state
machine on the run's fresh episodes at the same levels. The tree *holds* when at every
level it does no worse there than in the state machine by more than 0.1, the rule of
``--confirm`` (:mod:`evobt.learn.confirm`). The episodes are scored on worker processes,
one pool per detailed task and scenario, shared by all runs of the report.
"""

from __future__ import annotations

from dataclasses import dataclass

from evobt.evaluate.jobs import ScoringJob
from evobt.evaluate.scoring import make_task_scorer
from evobt.evaluate.workers import Workers, WorkerScorer, available_cores
from evobt.genome.tokens import Tree
from evobt.gp.config import LearnConfig
from evobt.learn.detailed_play import detailed_task, levels_checked, within
from evobt.tasks.registry import scenario_options

SLACK = 0.1


@dataclass(frozen=True)
class InDetail:
    """Per level: the success rate in the state machine and in the detailed simulator, and
    the detailed simulator's episodes."""

    levels: dict[str, tuple[float, float, int]]

    @property
    def holds(self) -> bool:
        return all(within(detailed, machine, SLACK) for machine, detailed, _ in self.levels.values())


class DetailedPlayer:
    """Plays trees in one detailed simulator for many runs, on shared worker processes."""

    def __init__(self, name: str, episodes: int) -> None:
        self.name = name
        self.episodes = episodes
        self._workers: dict[tuple[int, float], Workers] = {}

    def check(self, config: LearnConfig, tree: Tree, seed: int, machine_episodes: int) -> InDetail:
        machine = config.load_task()
        detailed = detailed_task(config, self.name)
        key = (config.scenario, config.delta)
        if key not in self._workers:
            job = ScoringJob.of(detailed, self.name, "auto", scenario_options(config.scenario, config.delta))
            self._workers[key] = Workers(job, max(2, available_cores()))
        levels = {}
        for level in levels_checked(config, machine, detailed):
            _, done = make_task_scorer(machine, level, seed)([tree] * machine_episodes, range(machine_episodes))
            scorer = WorkerScorer(make_task_scorer(detailed, level, seed), (level, seed), self._workers[key])
            _, played = scorer.send([tree] * self.episodes, list(range(self.episodes)))
            levels[level] = (sum(done) / machine_episodes, sum(played) / self.episodes, self.episodes)
        return InDetail(levels)

    def close(self) -> None:
        for workers in self._workers.values():
            workers.close()
