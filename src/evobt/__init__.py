"""evobt: learn behavior trees with genetic programming in unpredictable environments.

The paper's pick-and-place task is built in; :func:`evaluate` scores a tree on it.
:func:`check_task` tries a task of your own (see ``docs/tasks.md``).

The names below are loaded from their modules on first use, so that ``import evobt``
(which every ``evobt`` command line runs first) costs little.
"""

from __future__ import annotations

import importlib

from evobt.gp.compiled import register_loader
from evobt.plan.scoring import register_scorer
from evobt.version import __version__

_MODULES = {
    "Evaluation": "evobt.evaluate.api",
    "evaluate": "evobt.evaluate.api",
    "evaluate_many": "evobt.evaluate.api",
    "check_task": "evobt.tasks.check",
}
__all__ = ["Evaluation", "__version__", "check_task", "evaluate", "evaluate_many"]


def _load_compiled_loops() -> None:
    importlib.import_module("evobt.fast.variation")


# The compiled GP loops register themselves with evobt.gp, which sits below evobt.fast and
# never imports it. This runs before any other evobt module: the GP imports them through
# this loader the first time it asks for them (not built: ImportError, the Python loops).
register_loader(_load_compiled_loops)


def _task_scorer(task: object, faults: str, seed: int) -> object:
    from evobt.evaluate.scoring import make_task_scorer

    return make_task_scorer(task, faults, seed)  # type: ignore[arg-type]


# The planner repairs its plans on sampled episodes. It sits below the evaluators, which score
# the paper's task compiled, so they are handed to it here (imported when it first plays).
register_scorer(_task_scorer)  # type: ignore[arg-type]

# evobt.evaluate is a sub-package and, here, a function. Importing a sub-package binds it as
# an attribute of this package, once: import it now (cheap, its names load on first use),
# then drop that binding, so that __getattr__ gives the function whatever is imported later.
importlib.import_module("evobt.evaluate")
del globals()["evaluate"]


def __getattr__(name: str) -> object:
    if name not in _MODULES:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_MODULES[name]), name)
