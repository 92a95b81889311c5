"""Planning: a tree made by backward chaining over a task's preconditions and effects.

:func:`make_plan` needs a task with a ``planning_model``
(:class:`evobt.tasks.PlanningModel`) and a simulator it can watch (``reset`` and
``make_behavior``, as :class:`evobt.tasks.SimulatorTask` has). ``evobt plan`` prints its
tree, and ``evobt learn --init plan`` starts learning from it.
"""

from evobt.plan.planner import Plan, PlanError, make_plan, planning_level

__all__ = ["Plan", "PlanError", "make_plan", "planning_level"]
