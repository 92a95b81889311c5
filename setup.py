"""Builds the optional compiled evaluator and variation; everything else is in pyproject.toml.

The extension mirrors the Python engine's floating point operation by operation, so it
is compiled without contraction into fused multiply-adds. It is optional: if it cannot
be built, evobt installs anyway and the "auto" engine falls back to "reference". The
compiled variation (the GP's offspring-making) is optional in the same way: without it
the GP uses its Python definition, with the same results. So is the engine's compiled
tick loop, which calls a task's Python behaviors; without it the engine ticks in Python.
"""

import hashlib
import sys
from pathlib import Path

from setuptools import Extension, setup

if sys.platform == "win32":
    FLAGS = ["/O2", "/fp:precise"]
else:
    FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]

EVALUATOR_SOURCE = "src/evobt/fast/_pickplace.c"
VARIATION_SOURCE = "src/evobt/fast/_variation.c"
TICK_SOURCE = "src/evobt/engine/_tick.c"


def source_hash(source: str) -> str:
    """Each extension knows the hash of the source it was built from, so a stale build is noticed."""
    return hashlib.sha256((Path(__file__).parent / source).read_bytes()).hexdigest()


setup(
    ext_modules=[
        Extension(
            "evobt.fast._pickplace",
            sources=[EVALUATOR_SOURCE],
            define_macros=[("SOURCE_SHA256", f'"{source_hash(EVALUATOR_SOURCE)}"')],
            extra_compile_args=FLAGS,
            optional=True,
        ),
        Extension(
            "evobt.fast._variation",
            sources=[VARIATION_SOURCE],
            define_macros=[("SOURCE_SHA256", f'"{source_hash(VARIATION_SOURCE)}"')],
            extra_compile_args=FLAGS,
            optional=True,
        ),
        Extension(
            "evobt.engine._tick",
            sources=[TICK_SOURCE],
            define_macros=[("SOURCE_SHA256", f'"{source_hash(TICK_SOURCE)}"')],
            extra_compile_args=FLAGS,
            optional=True,
        ),
    ]
)
