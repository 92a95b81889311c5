"""Finding a task by name: ``pickplace``, ``bricks``, ``bricks-clutter``, ``microwave``, ``courier``, the chores
(``dishes``, ``restock``, ``assembly``, ``assembly-3`` to ``assembly-9``), ``mujoco``, ``robosuite``, or
``package.module:NAME`` of a user, or ``model:PATH``, a model fitted by ``evobt model fit``.

``NAME`` may be a Task object, a Task class, or a function returning a Task; it is
called with the options given (a scenario, say), or with none. A user's task is checked
with :func:`evobt.check_task` unless asked not to, and every problem is a one-line
:class:`EvobtError`.
"""

from __future__ import annotations

import importlib
import inspect
import sys
from typing import Any

from evobt.errors import EvobtError
from evobt.tasks.base import Task

BUILT_IN = {
    "pickplace": "evobt.tasks.pickplace.task:PickPlaceTask",
    "bricks": "evobt.tasks.bricks:BricksTask",
    "bricks-clutter": "evobt.tasks.bricks:ClutteredBricksTask",
    "microwave": "evobt.tasks.microwave:MicrowaveTask",
    "courier": "evobt.tasks.courier:CourierTask",
    "dishes": "evobt.tasks.chores.dishes:DishesTask",
    "restock": "evobt.tasks.chores.restock:RestockTask",
    "assembly": "evobt.tasks.chores.assembly:AssemblyTask",
    **{f"assembly-{steps}": f"evobt.tasks.chores.assembly:ASSEMBLY_{steps}" for steps in range(3, 10)},
    "mujoco": "evobt.sims.mujoco.task:MujocoTask",
    "robosuite": "evobt.sims.robosuite.task:RobosuiteTask",
}
"""By module path, so that a task of a higher layer (MuJoCo, under ``sims``) is named here without an import."""


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


def _import(spec: str) -> Any:
    module_name, _, attribute = spec.partition(":")
    if not module_name or not attribute:
        raise EvobtError(f"a task is named 'package.module:NAME', not {spec!r}")
    if "" not in sys.path and "." not in sys.path:
        sys.path.insert(0, "")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise EvobtError(f"cannot import task module {module_name!r}: {_one_line(exc)}") from None
    except Exception as exc:
        problem = f"{type(exc).__name__}: {_one_line(exc)}"
        raise EvobtError(f"task module {module_name!r} failed on import: {problem}") from None
    try:
        return getattr(module, attribute)
    except AttributeError:
        raise EvobtError(f"task module {module_name!r} has no {attribute!r}") from None


SHOWN_PROBLEMS = 3


def check_problems_message(spec: str, problems: list[str]) -> str:
    """One line: the first few problems and how many more there are."""
    shown = "; ".join(problems[:SHOWN_PROBLEMS])
    more = len(problems) - SHOWN_PROBLEMS
    count = f"{len(problems)} problem{'s' if len(problems) > 1 else ''}"
    return f"task {spec!r} failed its check ({count}): {shown}" + (f"; and {more} more" if more > 0 else "")


def _takes(maker: Any, option: str) -> bool:
    """Whether the task's class or function has a parameter ``option`` (or takes any keyword)."""
    try:
        parameters = inspect.signature(maker).parameters.values()
    except (TypeError, ValueError):
        return True
    return any(p.name == option or p.kind is p.VAR_KEYWORD for p in parameters)


def scenario_options(scenario: int | None, delta: float | None) -> dict[str, Any]:
    """The pick-and-place options for a task made by name: those given and not at their defaults
    (scenario 1, delta 0), so that a task without them is refused only when they matter."""
    options: dict[str, Any] = {}
    if scenario is not None and scenario != 1:
        options["scenario"] = scenario
    if delta is not None and delta != 0:
        options["delta"] = delta
    return options


MODEL_PREFIX = "model:"


def _fitted(spec: str, options: dict[str, Any]) -> Task:
    """A fitted model's file as a task: its scenario and faults are those it was fitted at."""
    from evobt.tasks.fitted.task import FittedTask  # only runs that play a model read one

    if options:
        raise EvobtError(f"task {spec!r} takes no {' or '.join(options)}: a model keeps those it was fitted with")
    path = spec[len(MODEL_PREFIX):]
    if not path:
        raise EvobtError("a model task is named 'model:PATH', the file 'evobt model fit' wrote")
    return FittedTask.from_file(path)


_PASSED_CHECK: set[tuple[str, str]] = set()
"""The user's tasks (name, options) that passed their check in this process: a run loads
its tasks more than once, and a detailed task's check plays hundreds of its episodes."""


def load_task(spec: str, *, check: bool = True, **options: Any) -> Task:
    """The task named ``spec``; ``options`` go to built-in task constructors.

    A user's task (``package.module:NAME``) is checked with :func:`evobt.check_task`
    unless ``check`` is false or it passed once in this process; its problems make one
    :class:`EvobtError`.
    """
    if not isinstance(spec, str):
        raise EvobtError(f"a task is named by a string such as 'package.module:NAME', not {spec!r}")
    if spec.startswith(MODEL_PREFIX):
        return _fitted(spec, options)
    target = _import(BUILT_IN.get(spec, spec))
    if isinstance(target, type) or callable(target) and not isinstance(target, Task):
        refused = [name for name in options if not _takes(target, name)]
        if refused:
            raise EvobtError(f"task {spec!r} takes no {' or '.join(refused)}")
        try:
            task = target(**options)
        except EvobtError:
            raise
        except Exception as exc:
            raise EvobtError(f"making task {spec!r} failed: {type(exc).__name__}: {_one_line(exc)}") from None
    else:
        if options:
            raise EvobtError(f"task {spec!r} takes no options (given: {', '.join(options)})")
        task = target
    if not any(hasattr(task, attribute) for attribute in ("vocabulary", "pools", "fault_levels", "score_episode")):
        raise EvobtError(f"{spec!r} is not a task: a {type(task).__name__} without the Task protocol's attributes")
    checked_as = (spec, repr(sorted(options.items())))
    if check and spec not in BUILT_IN and checked_as not in _PASSED_CHECK:
        from evobt.tasks.check import check_task  # the checker runs learning machinery that imports this module

        problems = check_task(task)
        if problems:
            raise EvobtError(check_problems_message(spec, problems))
        _PASSED_CHECK.add(checked_as)
    if not isinstance(task, Task):
        raise EvobtError(f"{spec!r} is not a task: it lacks the Task protocol's attributes")
    return task
