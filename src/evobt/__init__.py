"""evobt: learn behavior trees with genetic programming in unpredictable environments.

The paper's pick-and-place task is built in; :func:`evaluate` scores a tree on it.
:func:`check_task` tries a task of your own (see ``docs/tasks.md``).
"""

import contextlib

from evobt.evaluate import Evaluation, evaluate, evaluate_many
from evobt.tasks.check import check_task
from evobt.version import __version__

# The compiled GP loops register themselves with evobt.gp, which sits below evobt.fast and
# never imports it; this import runs before any other evobt module. Not built: Python loops.
with contextlib.suppress(ImportError):
    import evobt.fast.variation as _compiled_loops  # noqa: F401

# The planner repairs its plans on sampled episodes; it sits below the evaluators, which score
# the paper's task compiled, so they are handed to it here.
from evobt.evaluate.scoring import make_task_scorer  # noqa: E402
from evobt.plan.repair import register_scorer  # noqa: E402

register_scorer(make_task_scorer)

__all__ = ["Evaluation", "__version__", "check_task", "evaluate", "evaluate_many"]
