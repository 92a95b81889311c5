"""Builds the optional compiled evaluator and variation; everything else is in pyproject.toml.

The extension mirrors the Python engine's floating point operation by operation, so it
is compiled without contraction into fused multiply-adds. It is optional: if it cannot
be built, evobt installs anyway and the "auto" engine falls back to "reference". The
compiled variation (the GP's offspring-making) is optional in the same way: without it
the GP uses its Python definition, with the same results.
"""

import sys

from setuptools import Extension, setup

if sys.platform == "win32":
    FLAGS = ["/O2", "/fp:precise"]
else:
    FLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math"]

setup(
    ext_modules=[
        Extension(
            "evobt.fast._pickplace",
            sources=["src/evobt/fast/_pickplace.c"],
            extra_compile_args=FLAGS,
            optional=True,
        ),
        Extension(
            "evobt.fast._variation",
            sources=["src/evobt/fast/_variation.c"],
            extra_compile_args=FLAGS,
            optional=True,
        ),
    ]
)
