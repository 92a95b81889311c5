"""Confirmation in a detailed simulator: a learned tree counts when it also holds there.

The state machine is fast because it leaves things out; a detailed simulator (MuJoCo,
``confirm_in = "mujoco"``) shows what it left out, such as a second ``localise`` whose
turn of the base sweeps the cubes off the goal while the arm is stretched over it. So
the run's final candidates, best in the state machine first (the reported tree, then the
final selection's runners-up), are played there too:

- each on ``confirm_in_episodes`` episodes of its own at each level checked: without
  faults, and at the run's level when it has faults and the detailed task models it;
  and on :data:`MACHINE_EPISODES` state-machine episodes at the same levels;
- a candidate *holds* when at every level its success rate there is no lower than in
  the state machine by more than ``confirm_in_slack``;
- the reported tree is the first candidate that holds. Candidates are tried one at a
  time (each on the run's workers), so a run whose tree holds pays for that tree only.

When none of the ``confirm_in_candidates`` holds, a short local search repairs the
best one: every tree one polishing edit away (:func:`evobt.gp.racing.neighbours.neighbours`)
is screened in the state machine; the best :data:`REPAIR_TRIES` removals there and the
best as many other edits are tried in the detailed simulator, best in the state machine
first, and the first that holds, and keeps the state-machine success of the tree it
repairs within ``confirm_in_slack`` at every level, is reported (a broken tree fails in
both simulators alike, so it would hold). Removals get places of their own because
what the state machine does not see is most often a step too many (a second turn of the
base), whose removal the state machine rates a little worse. If none holds, the best
candidate is reported and the record says it does not hold.

Every candidate meets the same episodes in each simulator (common random numbers), drawn
from seeds of their own, so the confirmation repeats exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.jobs import ScoringJob
from evobt.evaluate.scoring import make_task_scorer
from evobt.evaluate.workers import Workers, WorkerScorer, available_cores
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer
from evobt.gp.config import LearnConfig
from evobt.gp.racing.neighbours import neighbours
from evobt.gp.racing.simplify import removals
from evobt.gp.structure import StructureChecker
from evobt.rng import mix64
from evobt.stats import wilson_interval
from evobt.tasks.base import Task, noise_free
from evobt.tasks.registry import load_task, scenario_options

MACHINE_EPISODES = 1000
"""State-machine episodes per candidate and level: the success rate a candidate must keep."""
REPAIR_SCREEN = 200
"""State-machine episodes on which a repair's neighbours are ranked."""
REPAIR_TRIES = 4
"""Removals, and as many other edits, of the best candidate tried in the detailed simulator
when no candidate holds."""
CONFIRM_SALT = 0xC0_5E_ED_11
REPAIR_SALT = 0x2E_9A_12_00


@dataclass
class Side:
    """Successes out of episodes, at one level, in one simulator."""

    successes: int
    episodes: int

    @property
    def rate(self) -> float:
        return self.successes / self.episodes

    def as_dict(self) -> dict[str, Any]:
        return {"success_rate": self.rate, "success_ci95": list(wilson_interval(self.successes, self.episodes)),
                "episodes": self.episodes}


@dataclass
class Checked:
    """One candidate in both simulators, level by level."""

    tree: Tree
    machine: dict[str, Side] = field(default_factory=dict)
    detailed: dict[str, Side] = field(default_factory=dict)

    def holds(self, slack: float) -> bool:
        return all(self.detailed[level].rate >= self.machine[level].rate - slack for level in self.detailed)

    def keeps(self, reference: Checked, slack: float) -> bool:
        """Whether at every level its state-machine success is no lower than ``reference``'s
        by more than ``slack``: a repair must not buy holding by completing nothing in both."""
        return all(self.machine[level].rate >= reference.machine[level].rate - slack for level in self.machine)

    def as_dict(self, slack: float) -> dict[str, Any]:
        return {
            "text": tree_to_text(self.tree),
            "holds": self.holds(slack),
            "levels": {
                level: {"state_machine": self.machine[level].as_dict(), "detailed": self.detailed[level].as_dict()}
                for level in self.detailed
            },
        }


@dataclass
class Confirmation:
    task: str
    levels: tuple[str, ...]
    chosen: Checked
    holds: bool
    tried: list[Checked]
    repaired: bool
    detailed_episodes: int
    machine_episodes: int

    def as_dict(self, slack: float) -> dict[str, Any]:
        return {
            "task": self.task,
            "levels": list(self.levels),
            "slack": slack,
            "holds": self.holds,
            "repaired": self.repaired,
            "chosen": self.chosen.as_dict(slack),
            "tried": [checked.as_dict(slack) for checked in self.tried],
            "detailed_episodes": self.detailed_episodes,
            "state_machine_episodes": self.machine_episodes,
        }


def detailed_task(config: LearnConfig, name: str = "") -> Task:
    """The task ``name`` (by default ``confirm_in``), for the run's scenario and delta,
    refused in one line when it cannot play the run's trees."""
    name = name or config.confirm_in
    task = load_task(name, **scenario_options(config.scenario, config.delta))
    if "deterministic" not in task.fault_levels:
        raise EvobtError(f"task {name!r} has no 'deterministic' level to confirm at")
    run_pool = config.load_task().pools[config.pool]
    missing = [leaf for leaf in run_pool.leaves if leaf not in task.vocabulary.leaves]
    if missing:
        raise EvobtError(f"task {name!r} cannot play the leaves {', '.join(missing)} of pool {config.pool!r}")
    return task


def levels_checked(config: LearnConfig, machine: Task, detailed: Task) -> tuple[str, ...]:
    """Without faults, and the run's level when it has faults and the detailed task models it."""
    if noise_free(machine, config.faults) or config.faults not in detailed.fault_levels:
        return ("deterministic",)
    return ("deterministic", config.faults)


class Confirmer:
    """Plays candidates in both simulators for one run, on its workers."""

    def __init__(self, config: LearnConfig, machine: Task, engine: str, tell: Callable[[str], None]) -> None:
        self.config = config
        self.machine = machine
        self.engine = engine
        self.tell = tell
        self.detailed = detailed_task(config)
        self.levels = levels_checked(config, machine, self.detailed)
        self.seed = mix64(config.seed ^ CONFIRM_SALT) >> 1
        size = config.workers or available_cores()
        job = ScoringJob.of(self.detailed, config.confirm_in, "auto", scenario_options(config.scenario, config.delta))
        self.workers = Workers(job, max(size, 1), config.executor, config.ray_address)
        self.detailed_episodes = 0
        self.machine_episodes = 0

    def _detailed_scorer(self, level: str) -> BatchScorer:
        local = make_task_scorer(self.detailed, level, self.seed)
        if self.workers.size < 2 and self.workers.executor == "local":
            return local
        scorer = WorkerScorer(local, (level, self.seed), self.workers)
        return scorer.send

    def _machine_scorer(self, level: str, seed: int) -> BatchScorer:
        return make_task_scorer(self.machine, level, seed, self.engine)

    def check(self, tree: Tree, what: str) -> Checked:
        checked = Checked(tree)
        count = self.config.confirm_in_episodes
        for level in self.levels:
            _, done = self._machine_scorer(level, self.seed)([tree] * MACHINE_EPISODES, range(MACHINE_EPISODES))
            checked.machine[level] = Side(sum(done), MACHINE_EPISODES)
            self.tell(f"confirming in {self.config.confirm_in}: {what}, {count} episodes at {level}")
            _, done = self._detailed_scorer(level)([tree] * count, range(count))
            checked.detailed[level] = Side(sum(done), count)
        self.machine_episodes += MACHINE_EPISODES * len(self.levels)
        self.detailed_episodes += count * len(self.levels)
        return checked

    def repair_options(self, tree: Tree, checker: StructureChecker, leaves: tuple[str, ...]) -> list[Tree]:
        """The removals and the other neighbours of ``tree`` best in the state machine at the
        run's level, :data:`REPAIR_TRIES` of each, best first."""
        options = [option for option in neighbours(tree, leaves) if checker.is_valid(option)]
        shorter = set(removals(tree))
        seed = mix64(self.config.seed ^ REPAIR_SALT) >> 1
        score = self._machine_scorer(self.config.faults, seed)
        fitness, _ = score([option for option in options for _ in range(REPAIR_SCREEN)],
                           list(range(REPAIR_SCREEN)) * len(options))
        self.machine_episodes += len(options) * REPAIR_SCREEN
        means = [math.fsum(fitness[k : k + REPAIR_SCREEN]) / REPAIR_SCREEN
                 for k in range(0, len(fitness), REPAIR_SCREEN)]
        ranked = sorted(range(len(options)), key=lambda index: -means[index])
        removed = [index for index in ranked if options[index] in shorter][:REPAIR_TRIES]
        edited = [index for index in ranked if options[index] not in shorter][:REPAIR_TRIES]
        return [options[index] for index in sorted(removed + edited, key=lambda index: -means[index])]

    def close(self) -> None:
        self.workers.close()


def confirm_in_detail(
    config: LearnConfig,
    machine: Task,
    candidates: list[Tree],
    checker: StructureChecker,
    engine: str = "auto",
    tell: Callable[[str], None] = lambda text: None,
) -> Confirmation:
    """The first of ``candidates`` (best first) that holds in ``config.confirm_in``, else a repaired one."""
    confirmer = Confirmer(config, machine, engine, tell)
    slack = config.confirm_in_slack
    tried: list[Checked] = []
    try:
        for number, tree in enumerate(candidates[: config.confirm_in_candidates], start=1):
            checked = confirmer.check(tree, f"candidate {number}")
            tried.append(checked)
            if checked.holds(slack):
                return _result(config, confirmer, checked, True, tried, repaired=False)
        leaves = machine.pools[config.pool].leaves
        options = confirmer.repair_options(candidates[0], checker, leaves)
        for number, option in enumerate(options, start=1):
            checked = confirmer.check(option, f"repair {number} of {len(options)}")
            tried.append(checked)
            if checked.holds(slack) and checked.keeps(tried[0], slack):
                return _result(config, confirmer, checked, True, tried, repaired=True)
        return _result(config, confirmer, tried[0], False, tried, repaired=False)
    finally:
        confirmer.close()


def _result(
    config: LearnConfig, confirmer: Confirmer, chosen: Checked, holds: bool, tried: list[Checked], repaired: bool
) -> Confirmation:
    return Confirmation(
        config.confirm_in, confirmer.levels, chosen, holds, tried, repaired,
        confirmer.detailed_episodes, confirmer.machine_episodes,
    )
