"""Tasks: what a tree is scored on. The paper's pick-and-place is :mod:`evobt.tasks.pickplace`."""
