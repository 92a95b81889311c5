"""Planning: a tree made by backward chaining over a task's preconditions and effects.

:func:`make_plan` needs a task with a ``planning_model``
(:class:`evobt.tasks.PlanningModel`) and a simulator it can watch (``reset`` and
``make_behavior``, as :class:`evobt.tasks.SimulatorTask` has). With ``repair``, the plan
for the tidy start is then repaired on sampled episodes of the run's level
(:mod:`evobt.plan.repair`; :class:`Repair` says what it did). ``evobt plan`` prints its
tree, and ``evobt learn --init plan`` starts learning from it.
"""

from evobt.plan.planner import Plan, PlanError, make_plan, planning_level
from evobt.plan.repair import Repair

__all__ = ["Plan", "PlanError", "Repair", "make_plan", "planning_level"]
