"""Lazy import of MuJoCo, with a headless OpenGL backend chosen before the first import."""

from __future__ import annotations

import os
from types import ModuleType

from evobt.errors import EvobtError


def load_mujoco() -> ModuleType:
    """The ``mujoco`` module; EGL rendering unless ``MUJOCO_GL`` says otherwise."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        import mujoco
    except ImportError:
        raise EvobtError("the MuJoCo simulator is not installed; install it with: pip install 'evobt[sim]'") from None
    return mujoco
