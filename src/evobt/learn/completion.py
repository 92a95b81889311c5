"""Saying so when learning finds nothing that completes the task.

A search whose fitness gives no path to the goal settles on the tree that costs least,
often one leaf that does nothing; its fitness then looks like any other. Two checks make
that visible:

- before a run starts, :func:`random_trees_check` plays random trees of the run's pool (as
  the search's first generation is drawn) for a moment, and says when none completes an
  episode: the search then has no completed episode to start from;
- after a run, :func:`final_warning` says when the reported tree completes less than
  :data:`COMPLETION_LEVEL` of its fresh episodes.

Each message names what would help: declaring preconditions and effects, a fitness that
pays for progress, a longer budget. Neither check changes the run.
"""

from __future__ import annotations

import time

from evobt.evaluate.scoring import make_task_scorer
from evobt.gp.config import LearnConfig
from evobt.gp.paper.operators import Operators
from evobt.rng import RandomStream, mix64
from evobt.tasks.base import Task

COMPLETION_LEVEL = 0.05
"""A reported tree that completes less than this share of its fresh episodes is reported as such."""
CHECK_SALT = 0xC0FFEE
"""The random trees and episodes of the check come from a stream of their own, not the run's."""
CHECK_TREES, CHECK_EPISODES, CHECK_SECONDS = 300, 4, 1.0


def what_would_help(task: Task) -> str:
    """The ways out, the planning model first where the task has none."""
    ways = ["a fitness that pays for each step toward the goal", "a longer budget (--episode-budget, --time-limit)"]
    if getattr(task, "planning_model", None) is None:
        ways.insert(0, "declaring the actions' preconditions and effects (a planning model, docs/planning.md)")
    return "; ".join(ways)


def random_trees_check(config: LearnConfig, task: Task, seconds: float = CHECK_SECONDS) -> str | None:
    """A warning when random trees of the run's pool complete no episode, else None (also
    when the task is too slow to play enough of them within ``seconds``)."""
    vocabulary = task.pools[config.pool].vocabulary
    rng = RandomStream(mix64(config.seed ^ CHECK_SALT))
    operators = Operators(vocabulary.conditions, vocabulary.actions, rng,
                          control_probability=config.control_probability,
                          condition_probability=config.condition_probability)
    score = make_task_scorer(task, config.faults, mix64(config.seed ^ CHECK_SALT) >> 1)
    started = time.monotonic()
    _, completed = score([operators.random_tree(1 + rng.below(max(1, 3 * config.initial_length)))], [CHECK_TREES])
    if any(completed):
        return None
    if time.monotonic() - started > seconds / (CHECK_TREES * CHECK_EPISODES / 4):
        return None  # episodes too dear to play enough of them in time
    deadline = started + seconds
    played = 1
    for index in range(CHECK_TREES):
        if time.monotonic() > deadline:
            return None
        length = 1 + rng.below(max(1, 3 * config.initial_length))
        tree = operators.random_tree(length)
        _, completed = score([tree] * CHECK_EPISODES, range(index * CHECK_EPISODES, (index + 1) * CHECK_EPISODES))
        if any(completed):
            return None
        played += CHECK_EPISODES
    return (f"note: {CHECK_TREES + 1} random trees of pool {config.pool!r} complete none of their {played} "
            f"episodes of {task.name!r} at {config.faults!r}: the search starts from nothing that completes the "
            f"task, and finds its way by the fitness alone. If it ends with nothing, what would help: "
            f"{what_would_help(task)}")


def final_warning(task: Task, success_rate: float, episodes: int, stop_reason: str) -> str | None:
    """A warning when the reported tree completes less than :data:`COMPLETION_LEVEL` of its
    ``episodes`` fresh episodes, else None."""
    if success_rate >= COMPLETION_LEVEL:
        return None
    share = "none" if success_rate == 0 else f"only {success_rate:.3f}"
    return (f"warning: the learned tree completes {share} of its {episodes} fresh episodes (the run stopped: "
            f"{stop_reason}); it has not learnt the task. What would help: {what_would_help(task)}")
