"""Brick assembly: stack bricks into a tower, a task built on the public Task API.

``bricks`` stacks three bricks from a tidy table; ``bricks-clutter`` four, from a table
where a brick may be in the way (:mod:`evobt.tasks.bricks.clutter`).
"""

from evobt.tasks.bricks.clutter import ClutteredBricksTask
from evobt.tasks.bricks.task import FAULT_LEVELS, SOLVED_TREE, BricksTask

__all__ = ["FAULT_LEVELS", "SOLVED_TREE", "BricksTask", "ClutteredBricksTask"]
