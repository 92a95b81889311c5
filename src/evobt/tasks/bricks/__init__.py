"""Brick assembly: stack three bricks into a tower, a task built on the public Task API."""

from evobt.tasks.bricks.task import FAULT_LEVELS, SOLVED_TREE, BricksTask

__all__ = ["FAULT_LEVELS", "SOLVED_TREE", "BricksTask"]
