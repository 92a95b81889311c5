"""The switch between the GP's compiled inner loops and their Python definitions.

:mod:`evobt.fast.variation` (a C extension, where built) holds compiled versions of the
variation, the racing search's newcomers, the knockout tournament and the fitness cache's
requests and sums; each gives the results and the random draws of its Python
definition. evobt.gp sits below evobt.fast and never imports it: the compiled module
registers itself here when imported, and ``import evobt`` (run before any of its modules)
registers a loader that imports it the first time it is asked for, so every process has
it where it is built. It is used unless the environment variable ``EVOBT_VARIATION=python``
is set or ``compiled=False`` is passed where offered; ``compiled=True`` requires it. The
Python definitions stay the readable ones, and the switch lets tests and benchmarks
compare the two.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Callable
from types import ModuleType

VARIATION_ENV = "EVOBT_VARIATION"

_registered: ModuleType | None = None
_loader: Callable[[], object] | None = None


def register_compiled(module: ModuleType) -> None:
    """Make ``module`` (``tournament``, ``request_all``, ``request_up_to``, ``add_ranges``,
    ``CompiledVariation``, ``CompiledNewcomers``) the compiled loops."""
    global _registered, _loader
    _registered, _loader = module, None


def register_loader(loader: Callable[[], object]) -> None:
    """``loader`` imports the compiled loops, which then call :func:`register_compiled`. It runs
    the first time the loops are asked for, so a process that never runs the GP (``evobt
    --version``, ``evobt show``) never imports them; an ImportError means they were not built."""
    global _loader
    if _registered is None:
        _loader = loader


def compiled_module(compiled: bool | None = None) -> ModuleType | None:
    """The registered compiled loops if asked for (or not refused and built), else None."""
    global _loader
    if compiled is False or (compiled is None and os.environ.get(VARIATION_ENV, "").strip().lower() == "python"):
        return None
    if _registered is None and _loader is not None:
        load, _loader = _loader, None
        with contextlib.suppress(ImportError):  # not built, or built from older source
            load()
    if compiled and _registered is None:
        raise ImportError("the compiled variation is not built (or was built from older source); run `make install`")
    return _registered
