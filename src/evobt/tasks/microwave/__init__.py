"""The microwave task: a robot puts a mug into a microwave from starts nobody tidied,
built on the public Task API (:mod:`evobt.tasks.microwave.task`)."""

from evobt.tasks.microwave.task import FAULT_LEVELS, SOLVED_TREE, MicrowaveTask

__all__ = ["FAULT_LEVELS", "SOLVED_TREE", "MicrowaveTask"]
