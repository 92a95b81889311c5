"""Playing trees in a detailed simulator and in the state machine side by side.

A tree *holds* in the detailed simulator (``confirm_in``, such as MuJoCo) when at every
level checked (without faults, and the run's level when it has faults and the detailed
task models it) its success rate there is no lower than in the state machine by more than
``confirm_in_slack``, and *clearly* when it loses no more than half that
(:data:`CLEAR_SHARE`). The state machine's rate is measured first, on
:data:`MACHINE_EPISODES` episodes; the detailed episodes, the dear ones, are then played
:data:`CHUNK` at a time, level after level in turn, as a sequential test (:func:`verdict`):
a level is decided as soon as the 95 % interval of its detailed success rate lies wholly
above the rate it must reach or wholly below it, and by its rate once it has had
``confirm_in_episodes``. So a tree that fails every episode costs a few episodes, a tree
that clearly holds no more than it needs, and one near the line (a success rate of 0.5,
where twenty episodes decide by luck) plays the most. The chunk does not depend on the
number of workers, so neither does the result. Every tree meets the same episodes in each
simulator (common random numbers), drawn from seeds of their own.
"""

from __future__ import annotations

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
from evobt.rng import mix64
from evobt.stats import wilson_interval
from evobt.tasks.base import Task, noise_free
from evobt.tasks.registry import load_task, scenario_options

MACHINE_EPISODES = 1000
"""State-machine episodes per candidate and level: the success rate a candidate must keep."""
CHUNK = 4
"""Detailed episodes played at a time for one level before the failures are counted."""
CLEAR_SHARE = 0.5
"""A tree holds *clearly* when at every level it loses no more than this share of the slack.

Twenty fresh episodes of a tree whose detailed rate is 0.88 against a state-machine 0.97
(a loss of 0.09 where 0.1 is allowed) hold about half the time: such a tree held on its
confirmation episodes by luck as much as by its behaviour."""
CONFIRM_SALT = 0xC0_5E_ED_11


@dataclass
class Side:
    """Successes out of episodes, at one level, in one simulator."""

    successes: int
    episodes: int

    @property
    def rate(self) -> float:
        return self.successes / self.episodes if self.episodes else 0.0

    def as_dict(self) -> dict[str, Any]:
        return {"success_rate": self.rate, "success_ci95": list(wilson_interval(self.successes, self.episodes)),
                "episodes": self.episodes}


def within(rate: float, reference: float, slack: float) -> bool:
    """Whether ``rate`` is no lower than ``reference`` by more than ``slack`` (a rate of
    0.45 is within 0.1 of 0.55, though 0.55 - 0.1 is a little more than 0.45 in floats)."""
    return rate >= reference - slack - 1e-9


def successes_needed(machine_rate: float, slack: float, episodes: int) -> int:
    """The fewest successes of ``episodes`` that hold against ``machine_rate``."""
    return next(count for count in range(episodes + 1) if within(count / episodes, machine_rate, slack)
                or count == episodes)


def verdict(side: Side, machine_rate: float, slack: float, most: int) -> bool | None:
    """Whether a level holds (True), cannot hold (False) or needs more episodes (None),
    after ``side``'s detailed episodes, of at most ``most``.

    Decided early when the 95 % interval of the detailed rate lies wholly on one side of
    the rate to reach, or when the episodes left could not lift it there; with ``most``
    played, by the rate itself."""
    needed = successes_needed(machine_rate, slack, most)
    if side.successes + most - side.episodes < needed:
        return False
    if side.episodes >= most:
        return True
    low, high = wilson_interval(side.successes, side.episodes)
    if not within(high, machine_rate, slack):
        return False
    if within(low, machine_rate, slack):
        return True
    return None


@dataclass
class Checked:
    """One candidate in both simulators, level by level."""

    tree: Tree
    machine: dict[str, Side] = field(default_factory=dict)
    detailed: dict[str, Side] = field(default_factory=dict)
    given_up: bool = False
    """Whether a level's detailed episodes showed that it cannot hold (:func:`verdict`)."""

    def holds(self, slack: float) -> bool:
        return not self.given_up and all(
            within(self.detailed[level].rate, self.machine[level].rate, slack) for level in self.detailed
        )

    def holds_clearly(self, slack: float) -> bool:
        """Whether it holds losing no more than :data:`CLEAR_SHARE` of the slack at any level."""
        return self.holds(slack) and self.margin() >= -CLEAR_SHARE * slack - 1e-9

    def keeps(self, reference: Checked, slack: float) -> bool:
        """Whether at every level its state-machine success is no lower than ``reference``'s
        by more than ``slack``: a repair must not buy holding by completing nothing in both."""
        return all(within(self.machine[level].rate, reference.machine[level].rate, slack) for level in self.machine)

    def margin(self) -> float:
        """How far its worst level played is from its state-machine success (0: as good there)."""
        return min(
            (side.rate - self.machine[level].rate for level, side in self.detailed.items() if side.episodes),
            default=-1.0,
        )

    def as_dict(self, slack: float) -> dict[str, Any]:
        return {
            "text": tree_to_text(self.tree),
            "holds": self.holds(slack),
            "holds_clearly": self.holds_clearly(slack),
            "given_up": self.given_up,
            "levels": {
                level: {"state_machine": self.machine[level].as_dict(), "detailed": self.detailed[level].as_dict()}
                for level in self.detailed
            },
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
        self.slack = config.confirm_in_slack
        self.detailed = detailed_task(config)
        self.levels = levels_checked(config, machine, self.detailed)
        self.seed = mix64(config.seed ^ CONFIRM_SALT) >> 1
        size = config.workers or available_cores()
        job = ScoringJob.of(self.detailed, config.confirm_in, "auto", scenario_options(config.scenario, config.delta))
        self.workers = Workers(job, max(size, 1), config.executor, config.ray_address)
        self._detailed_scorers = {level: self._detailed_scorer(level) for level in self.levels}
        self.detailed_episodes = 0
        self.machine_episodes = 0

    def _detailed_scorer(self, level: str) -> BatchScorer:
        """One level's detailed episodes, on the workers (which start only when first sent to)."""
        local = make_task_scorer(self.detailed, level, self.seed)
        if self.workers.home_only:
            return local
        scorer = WorkerScorer(local, (level, self.seed), self.workers)
        return scorer.send

    def machine_scorer(self, level: str, seed: int) -> BatchScorer:
        return make_task_scorer(self.machine, level, seed, self.engine)

    def in_machine(self, tree: Tree) -> Checked:
        """``tree`` with its state-machine success at each level (no detailed episodes yet)."""
        checked = Checked(tree)
        for level in self.levels:
            _, done = self.machine_scorer(level, self.seed)([tree] * MACHINE_EPISODES, range(MACHINE_EPISODES))
            checked.machine[level] = Side(sum(done), MACHINE_EPISODES)
        self.machine_episodes += MACHINE_EPISODES * len(self.levels)
        return checked

    def in_detail(self, checked: Checked, what: str) -> Checked:
        """Plays ``checked`` in the detailed simulator, :data:`CHUNK` episodes per level in
        turn, until every level is decided (:func:`verdict`); once one cannot hold, the
        others are not played on."""
        most = self.config.confirm_in_episodes
        checked.detailed = {level: Side(0, 0) for level in self.levels}
        open_levels = list(self.levels)
        while open_levels and not checked.given_up:
            for level in list(open_levels):
                side = checked.detailed[level]
                episodes = range(side.episodes, min(side.episodes + CHUNK, most))
                self.tell(f"confirming in {self.config.confirm_in}: {what}, episodes "
                          f"{episodes.start + 1}-{episodes.stop} of at most {most} at {level}")
                _, done = self._detailed_scorers[level]([checked.tree] * len(episodes), episodes)
                side.successes += sum(done)
                side.episodes = episodes.stop
                self.detailed_episodes += len(episodes)
                decided = verdict(side, checked.machine[level].rate, self.slack, most)
                if decided is False:
                    checked.given_up = True
                    break
                if decided:
                    open_levels.remove(level)
        return checked

    def check(self, tree: Tree, what: str) -> Checked:
        return self.in_detail(self.in_machine(tree), what)

    def close(self) -> None:
        self.workers.close()
