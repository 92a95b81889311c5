"""Pictures of trees, SVG and PNG, in the paper's figure style.

With Graphviz's ``dot`` on the PATH the DOT graph of :mod:`evobt.export.dot` is
rendered by it; otherwise, or if ``dot`` fails, evobt's own tidy layout is drawn (SVG
by hand, PNG with Pillow), so a picture never needs a system binary. The learning run
writes its ``tree.png`` with :func:`write_png`.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from collections.abc import Sequence
from pathlib import Path

from evobt.errors import EvobtError
from evobt.export.dot import to_dot
from evobt.export.nested import nest
from evobt.export.png import render_png

RENDERERS = ("auto", "graphviz", "python")
DOT_TIMEOUT_SECONDS = 60


def _checked(tree: Sequence[str]) -> tuple[str, ...]:
    tokens = tuple(tree)
    try:
        nest(tokens)
    except (ValueError, IndexError):
        raise EvobtError("cannot draw: the tokens are not a well-formed tree") from None
    return tokens


def _graphviz(tokens: tuple[str, ...], output_format: str) -> bytes | None:
    """``dot -T<format>`` output, or None when ``dot`` is missing or fails."""
    binary = shutil.which("dot")
    if binary is None:
        return None
    try:
        done = subprocess.run(
            [binary, f"-T{output_format}"],
            input=to_dot(tokens).encode("utf-8"),
            capture_output=True,
            timeout=DOT_TIMEOUT_SECONDS,
            check=False,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return done.stdout if done.returncode == 0 and done.stdout else None


def _render(tree: Sequence[str], output_format: str, renderer: str) -> bytes:
    if renderer not in RENDERERS:
        raise EvobtError(f"unknown renderer {renderer!r}; choose from {', '.join(RENDERERS)}")
    tokens = _checked(tree)
    if renderer != "python":
        drawn = _graphviz(tokens, output_format)
        if drawn is not None:
            return drawn
        if renderer == "graphviz":
            raise EvobtError("Graphviz 'dot' is not installed or failed; use the python renderer")
    if output_format == "png":
        return render_png(tokens)
    from evobt.export.svg import render_svg  # its XML escaping imports urllib and http: 20 ms a learning run skips

    return render_svg(tokens).encode("utf-8")


def svg_bytes(tree: Sequence[str], renderer: str = "auto") -> bytes:
    return _render(tree, "svg", renderer)


def png_bytes(tree: Sequence[str], renderer: str = "auto") -> bytes:
    return _render(tree, "png", renderer)


def _write(path: str | os.PathLike[str], data: bytes) -> None:
    try:
        Path(path).write_bytes(data)
    except OSError as exc:
        raise EvobtError(f"cannot write {path}: {exc.strerror or exc}") from None


def write_png(tree: Sequence[str], path: str | os.PathLike[str], renderer: str = "auto") -> None:
    """Draw ``tree`` (a token sequence) as a PNG file at ``path``, whatever its suffix."""
    _write(path, png_bytes(tree, renderer))


def write_svg(tree: Sequence[str], path: str | os.PathLike[str], renderer: str = "auto") -> None:
    """Draw ``tree`` (a token sequence) as an SVG file at ``path``."""
    _write(path, svg_bytes(tree, renderer))
