"""Planning: a tree made by backward chaining over a task's preconditions and effects.

:func:`make_plan` needs a task with a ``planning_model``
(:class:`evobt.tasks.PlanningModel`) and a simulator it can watch (``reset`` and
``make_behavior``, as :class:`evobt.tasks.SimulatorTask` has). With ``repair``, the plan
for the tidy start is then repaired on sampled episodes of the run's level
(:mod:`evobt.plan.repair`; :class:`Repair` says what it did). ``evobt plan`` prints its
tree, and ``evobt learn --init plan`` starts learning from it.
"""

from __future__ import annotations

import importlib

_MODULES = {
    "Plan": "evobt.plan.planner",
    "PlanError": "evobt.plan.planner",
    "make_plan": "evobt.plan.planner",
    "planning_level": "evobt.plan.planner",
    "Repair": "evobt.plan.repair",
}
__all__ = ["Plan", "PlanError", "Repair", "make_plan", "planning_level"]


def __getattr__(name: str) -> object:
    """The names load on first use, so that ``import evobt`` (which hands the planner its
    scorer, :mod:`evobt.plan.scoring`) does not load the planner."""
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_MODULES[name]), name)
