"""A run's best tree in a detailed simulator too, for an experiment's report.

Each run's best tree is played in the detailed simulator (``Comparison.detailed``, such as
MuJoCo) on episodes of the run's fresh seed, at the levels a confirmation checks
(without faults, and at the run's level), and set against its success in the state
machine on the run's fresh episodes at the same levels. The tree *holds* when at every
level it does no worse there than in the state machine by more than 0.1, the rule of
``--confirm`` (:mod:`evobt.learn.confirm`). The episodes are scored on worker processes,
one pool per detailed task and scenario, shared by all runs of the report.

Detailed episodes are dear (a scenario 3 tree's 20 MuJoCo episodes at two levels take
about a minute), and a report is made again whenever runs are added to an experiment.
So what a run's tree gave is kept in the run folder (:data:`RECORD_NAME`) with what it
was played on (simulator, tree, seed, episodes, evobt version), and replayed only when
one of those differs or the record cannot be read.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evobt.evaluate.jobs import ScoringJob
from evobt.evaluate.scoring import make_task_scorer
from evobt.evaluate.workers import Workers, WorkerScorer, available_cores
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.gp.config import LearnConfig
from evobt.learn.detailed_play import detailed_task, levels_checked, within
from evobt.learn.files import atomic_write_text
from evobt.tasks.registry import scenario_options
from evobt.version import __version__

SLACK = 0.1
RECORD_NAME = "in-detail.json"
"""The file of a run folder that keeps its tree's detailed results for later reports."""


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

    def check(self, config: LearnConfig, tree: Tree, seed: int, machine_episodes: int,
              folder: Path | None = None) -> InDetail:
        """``tree`` in both simulators; with ``folder``, as recorded there when it was played
        on the same episodes, and recorded there when it was not."""
        played_on = {"task": self.name, "tree": tree_to_text(tree), "seed": seed, "episodes": self.episodes,
                     "state_machine_episodes": machine_episodes, "evobt_version": __version__}
        if folder is not None and (recorded := _recorded(folder / RECORD_NAME, played_on)) is not None:
            return recorded
        result = self._play(config, tree, seed, machine_episodes)
        if folder is not None:
            levels = {level: {"state_machine": machine, "detailed": detailed, "episodes": episodes}
                      for level, (machine, detailed, episodes) in result.levels.items()}
            atomic_write_text(folder / RECORD_NAME, json.dumps({**played_on, "levels": levels}, indent=1) + "\n")
        return result

    def _play(self, config: LearnConfig, tree: Tree, seed: int, machine_episodes: int) -> InDetail:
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


def _recorded(path: Path, played_on: dict[str, Any]) -> InDetail | None:
    """The record at ``path`` if it was played on ``played_on``; None when missing, other or unreadable."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        if any(record.get(key) != value for key, value in played_on.items()):
            return None
        return InDetail({
            str(level): (float(side["state_machine"]), float(side["detailed"]), int(side["episodes"]))
            for level, side in record["levels"].items()
        })
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        return None
