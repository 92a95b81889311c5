"""Household and workcell chores: long chains of actions per item, no planning model, and
a fitness paid at the end (``dishes``, ``restock``, ``assembly`` and ``assembly-3`` to
``assembly-9``)."""

from evobt.tasks.chores.assembly import AssemblyTask
from evobt.tasks.chores.dishes import DishesTask
from evobt.tasks.chores.restock import RestockTask

__all__ = ["AssemblyTask", "DishesTask", "RestockTask"]
