"""The user's main script, as seen by helper processes started with ``spawn``.

A spawned process runs the parent's main file (or ``-m`` module) again before anything
else. A user's script without an ``if __name__ == "__main__":`` guard would then learn a
second time inside every helper. A helper needs the script only when the task is defined
in it; otherwise the script is hidden from it (:func:`main_for_helpers`). When the task
is defined there, the script is imported only if that runs nothing but definitions
(:func:`main_runs_on_import` says what it would run); else the run scores in its own
process and says why.
"""

from __future__ import annotations

import ast
import contextlib
import os
import sys
from collections.abc import Iterator

DEFINITIONS = (ast.Import, ast.ImportFrom, ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Pass)


@contextlib.contextmanager
def main_for_helpers(needed: bool) -> Iterator[None]:
    """Helpers started inside this block import the main script only if ``needed``.

    Otherwise its file name and module spec are hidden while they start, which is what
    multiprocessing reads to run it again. A program read from standard input
    (``python -``) has only a placeholder name, which is hidden either way."""
    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    hidden: dict[str, object] = {}
    name = getattr(main, "__file__", None)
    if name is not None and (not needed or not os.path.exists(name)):
        hidden["__file__"] = name
        del main.__file__
    if not needed and getattr(main, "__spec__", None) is not None:
        hidden["__spec__"] = main.__spec__
        main.__spec__ = None
    try:
        yield
    finally:
        for attribute, value in hidden.items():
            setattr(main, attribute, value)


def main_runs_on_import() -> str:
    """What importing the main script would run besides definitions ("" if nothing).

    Definitions are imports, functions, classes, assignments with no call in them and
    docstrings; anything else (a call, a loop, a ``with``) may start a run, so a helper
    does not import the script. A script with no file (an interactive session, a notebook)
    cannot be imported by a helper at all."""
    main = sys.modules.get("__main__")
    path = getattr(main, "__file__", None)
    if main is None or path is None or not os.path.exists(path):
        return "the main program has no file that a worker process could import"
    return script_runs_on_import(path)


def script_runs_on_import(path: str) -> str:
    """What importing the script at ``path`` would run besides definitions ("" if nothing)."""
    try:
        with open(path, encoding="utf-8") as handle:
            module = ast.parse(handle.read(), path)
    except (OSError, SyntaxError, UnicodeDecodeError, ValueError):
        return f"{os.path.basename(path)} cannot be read"
    for statement in module.body:
        if not _only_defines(statement):
            return f"{os.path.basename(path)} runs code when imported (line {statement.lineno})"
    return ""


def _only_defines(statement: ast.stmt) -> bool:
    if isinstance(statement, DEFINITIONS):
        return True
    if isinstance(statement, ast.Expr):
        return isinstance(statement.value, ast.Constant)
    if isinstance(statement, ast.Assign | ast.AnnAssign):
        return statement.value is None or not any(isinstance(node, ast.Call) for node in ast.walk(statement.value))
    if isinstance(statement, ast.If):
        return _is_main_guard(statement.test) and all(_only_defines(inner) for inner in statement.orelse)
    return False


def _is_main_guard(test: ast.expr) -> bool:
    """``__name__ == "__main__"``, either way round."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.ops[0], ast.Eq)):
        return False
    sides = {ast.unparse(test.left), ast.unparse(test.comparators[0])}
    return sides == {"__name__", "'__main__'"}
