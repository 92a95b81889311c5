"""Builds the optional compiled evaluator and variation; everything else is in pyproject.toml.

The extension mirrors the Python engine's floating point operation by operation, so it
is compiled without contraction into fused multiply-adds. It is optional: if it cannot
be built, evobt installs anyway and the "auto" engine falls back to "reference". The
compiled variation (the GP's offspring-making) is optional in the same way: without it
the GP uses its Python definition, with the same results. So is the MuJoCo particle
filter's ray casting, whose numpy definition gives the same ranges.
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
RAYCAST_SOURCE = "src/evobt/sims/mujoco/_raycast.c"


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
            "evobt.sims.mujoco._raycast",
            sources=[RAYCAST_SOURCE],
            define_macros=[("SOURCE_SHA256", f'"{source_hash(RAYCAST_SOURCE)}"')],
            extra_compile_args=FLAGS,
            optional=True,
        ),
    ]
)
