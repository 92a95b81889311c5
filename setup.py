"""Builds the optional compiled extensions; everything else is in pyproject.toml.

The compiled evaluator mirrors the Python engine's floating point operation by
operation, so every extension is compiled without contraction into fused multiply-adds.
Each is optional: if it cannot be built, evobt installs anyway and uses the readable
Python definition it mirrors, with the same results: the "auto" engine falls back to
"reference", the GP to its Python variation, the tick engine of Python tasks to its
Python loop, and the MuJoCo particle filter to its numpy ray casting.
"""

import hashlib
import sys
from pathlib import Path

from setuptools import Extension, setup

if sys.platform == "win32":
    FLAGS = ["/O2", "/fp:precise"]
else:
    FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]

EXTENSIONS = {
    "evobt.fast._pickplace": "src/evobt/fast/_pickplace.c",
    "evobt.fast._variation": "src/evobt/fast/_variation.c",
    "evobt.engine._tick": "src/evobt/engine/_tick.c",
    "evobt.tasks.fitted._machine": "src/evobt/tasks/fitted/_machine.c",
    "evobt.sims.mujoco._raycast": "src/evobt/sims/mujoco/_raycast.c",
}


def source_hash(source: str) -> str:
    """Each extension knows the hash of the source it was built from, so a stale build is noticed."""
    return hashlib.sha256((Path(__file__).parent / source).read_bytes()).hexdigest()


setup(
    ext_modules=[
        Extension(
            name,
            sources=[source],
            define_macros=[("SOURCE_SHA256", f'"{source_hash(source)}"')],
            extra_compile_args=FLAGS,
            optional=True,
        )
        for name, source in EXTENSIONS.items()
    ]
)
