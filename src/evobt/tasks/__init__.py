"""Tasks: what a tree is scored on, and the public API for tasks of your own.

The paper's pick-and-place is :mod:`evobt.tasks.pickplace`; brick tower assembly,
:mod:`evobt.tasks.bricks`, is built on this API alone. See ``docs/tasks.md``.
"""

from __future__ import annotations

from evobt.tasks.base import EpisodeOutcome, Pool, SimulatorTask, Task, pool_from_lists
from evobt.tasks.planning import ActionRule, PlanningModel, planning_model_from_toml
from evobt.tasks.registry import load_task

__all__ = [
    "ActionRule",
    "EpisodeOutcome",
    "PlanningModel",
    "Pool",
    "SimulatorTask",
    "Task",
    "check_task",
    "load_task",
    "planning_model_from_toml",
    "pool_from_lists",
]


def __getattr__(name: str) -> object:
    """``check_task`` is loaded on first use: learning a built-in task never checks one."""
    if name != "check_task":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    from evobt.tasks.check import check_task

    return check_task
