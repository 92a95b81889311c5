"""The font pictures are drawn and measured with: DejaVu Sans, which matplotlib ships.

DejaVu has the ``→`` mark; if it cannot be found, Pillow's built-in font is used and
the Sequence mark falls back to ``->``. The font is found without importing matplotlib
(which takes a large part of a second).
"""

from __future__ import annotations

import importlib.util
from functools import cache
from pathlib import Path

from PIL import ImageFont

LABEL_SIZE = 13
MARK_SIZE = 18

Font = ImageFont.FreeTypeFont | ImageFont.ImageFont


@cache
def _dejavu(bold: bool) -> Path | None:
    spec = importlib.util.find_spec("matplotlib")
    if spec is None or spec.origin is None:
        return None
    data = Path(spec.origin).with_name("mpl-data")  # what matplotlib.get_data_path() gives
    path = data / "fonts" / "ttf" / ("DejaVuSans-Bold.ttf" if bold else "DejaVuSans.ttf")
    return path if path.is_file() else None


def has_dejavu() -> bool:
    return _dejavu(False) is not None and _dejavu(True) is not None


@cache
def font(size: float, bold: bool = False) -> Font:
    path = _dejavu(bold)
    if path is not None:
        return ImageFont.truetype(str(path), size)
    return ImageFont.load_default(size)


def mark_text(mark: str) -> str:
    """The control mark as the available font can draw it."""
    return mark if has_dejavu() else mark.replace("→", "->")


def label_width(label: str, scale: float = 1.0) -> float:
    """Drawn width of a leaf label at ``scale``, in pixels of that scale."""
    return font(LABEL_SIZE * scale).getlength(label) / scale
