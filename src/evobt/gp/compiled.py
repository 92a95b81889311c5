"""The switch between the GP's compiled inner loops and their Python definitions.

:mod:`evobt.fast.variation` (a C extension, where built) holds compiled versions of the
variation, the racing search's newcomers, the knockout tournament and the fitness cache's
requests and sums; each gives the results and the random draws of its Python
definition. evobt.gp sits below evobt.fast
and never imports it: the compiled module registers itself here when imported, and
``import evobt`` (run before any of its modules) imports it, so every process has it
where it is built. It is used unless the environment variable ``EVOBT_VARIATION=python``
is set or ``compiled=False`` is passed where offered; ``compiled=True`` requires it. The
Python definitions stay the readable ones, and the switch lets tests and benchmarks
compare the two.
"""

from __future__ import annotations

import os
from types import ModuleType

VARIATION_ENV = "EVOBT_VARIATION"

_registered: ModuleType | None = None


def register_compiled(module: ModuleType) -> None:
    """Make ``module`` (``tournament``, ``request_all``, ``request_up_to``, ``add_ranges``,
    ``CompiledVariation``, ``CompiledNewcomers``) the compiled loops."""
    global _registered
    _registered = module


def compiled_module(compiled: bool | None = None) -> ModuleType | None:
    """The registered compiled loops if asked for (or not refused and built), else None."""
    if compiled is False or (compiled is None and os.environ.get(VARIATION_ENV, "").strip().lower() == "python"):
        return None
    if compiled and _registered is None:
        raise ImportError("the compiled variation is not built (or was built from older source); run `make install`")
    return _registered
