"""PNG drawn with Pillow from the pure-Python layout (no Graphviz needed)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from PIL import Image, ImageDraw

from evobt.errors import EvobtError
from evobt.export.fonts import LABEL_SIZE, MARK_SIZE, font, label_width, mark_text
from evobt.export.layout import Placed, layout
from evobt.export.png_encoding import encode_png
from evobt.export.style import EDGE_COLOUR, style_of

MAX_PIXELS = 40_000_000
DASH_DEGREES, GAP_DEGREES = 9.0, 6.0


def _dashed_ellipse(draw: ImageDraw.ImageDraw, box: tuple[float, float, float, float], colour: str, width: int) -> None:
    start = 0.0
    while start < 360.0:
        draw.arc(box, start, min(start + DASH_DEGREES, 360.0), fill=colour, width=width)
        start += DASH_DEGREES + GAP_DEGREES


def _draw_node(draw: ImageDraw.ImageDraw, node: Placed, scale: float) -> None:
    style = style_of(node.node)
    x, y = node.x * scale, node.y * scale
    half_w, half_h = node.width * scale / 2, node.height * scale / 2
    box = (x - half_w, y - half_h, x + half_w, y + half_h)
    line = max(1, round((2.0 if style.bold else 1.2) * scale))
    if style.shape == "box":
        draw.rectangle(box, fill=style.fill, outline=style.outline, width=line)
        draw.text((x, y), mark_text(node.label), fill="#000000", font=font(MARK_SIZE * scale, bold=True), anchor="mm")
        return
    if style.dashed:
        draw.ellipse(box, fill=style.fill)
        _dashed_ellipse(draw, box, style.outline, line)
    else:
        draw.ellipse(box, fill=style.fill, outline=style.outline, width=line)
    draw.text((x, y), node.label, fill="#000000", font=font(LABEL_SIZE * scale), anchor="mm")


def render_png(tree: Sequence[str], scale: float = 2.0) -> bytes:
    """PNG bytes of the tree; ``scale`` multiplies every length (2 gives crisp text)."""
    placed = layout(tree, label_width)
    size = (math.ceil(placed.width * scale), math.ceil(placed.height * scale))
    if size[0] * size[1] > MAX_PIXELS:
        raise EvobtError(f"the tree is too large to draw as PNG ({size[0]}x{size[1]} pixels); write SVG instead")
    image = Image.new("RGB", size, "#ffffff")
    draw = ImageDraw.Draw(image)
    edge = max(1, round(1.2 * scale))
    for node in placed.nodes:
        if node.parent is not None:
            parent = placed.nodes[node.parent]
            top = (node.x * scale, (node.y - node.height / 2) * scale)
            bottom = (parent.x * scale, (parent.y + parent.height / 2) * scale)
            draw.line([bottom, top], fill=EDGE_COLOUR, width=edge)
    for node in placed.nodes:
        _draw_node(draw, node, scale)
    return encode_png(image)
