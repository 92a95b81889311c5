"""The switch between the GP's compiled inner loops and their Python definitions.

:mod:`evobt.fast.variation` (a C extension, where built) holds compiled versions of the
variation, the knockout tournament and the fitness cache's requests; each gives the
results and the random draws of its Python definition. They are used where built unless
the environment variable ``EVOBT_VARIATION=python`` is set or ``compiled=False`` is
passed where offered; ``compiled=True`` requires them. The Python definitions stay the
readable ones, and the switch lets tests and benchmarks compare the two.
"""

from __future__ import annotations

import importlib
import os
from types import ModuleType

VARIATION_ENV = "EVOBT_VARIATION"


def compiled_module(compiled: bool | None = None) -> ModuleType | None:
    """:mod:`evobt.fast.variation` if asked for (or not refused and built), else None."""
    if compiled is False or (compiled is None and os.environ.get(VARIATION_ENV, "").strip().lower() == "python"):
        return None
    try:
        return importlib.import_module("evobt.fast.variation")
    except ImportError:
        if compiled:
            raise
        return None
