"""Importing robosuite quietly, in its own interpreter.

robosuite's ``macros`` module imports ``robosuite.macros_private`` and warns when it is
missing; an in-memory module of that name, registered before the first import, both
silences it and sets the console's log level, without writing into site-packages. The
numba cache goes to a folder of evobt's own when site-packages cannot be written.
"""

from __future__ import annotations

import os
import sys
import tempfile
import types
import warnings
from pathlib import Path
from types import ModuleType


def import_robosuite() -> ModuleType:
    """The ``robosuite`` module, imported once with its warnings kept off the protocol's stdout."""
    if "robosuite" in sys.modules:
        return sys.modules["robosuite"]
    os.environ.setdefault("MUJOCO_GL", "egl")
    os.environ.setdefault("NUMBA_CACHE_DIR", str(Path(tempfile.gettempdir()) / "evobt-numba-cache"))
    private = types.ModuleType("robosuite.macros_private")
    private.CONSOLE_LOGGING_LEVEL = "ERROR"  # type: ignore[attr-defined]
    sys.modules["robosuite.macros_private"] = private
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import robosuite
    return robosuite
