"""SVG written by hand from the pure-Python layout (no Graphviz needed)."""

from __future__ import annotations

from collections.abc import Sequence
from xml.sax.saxutils import escape, quoteattr

from evobt.export.fonts import LABEL_SIZE, MARK_SIZE, label_width
from evobt.export.layout import layout
from evobt.export.style import EDGE_COLOUR, FONT_FAMILY, style_of


def render_svg(tree: Sequence[str]) -> str:
    """A standalone SVG document of the tree in the paper's figure style."""
    placed = layout(tree, label_width)
    width, height = placed.width, placed.height
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
        f'viewBox="0 0 {width:.1f} {height:.1f}">',
        f'<rect x="0" y="0" width="{width:.1f}" height="{height:.1f}" fill="#ffffff"/>',
        f'<g stroke="{EDGE_COLOUR}" stroke-width="1.2">',
    ]
    for node in placed.nodes:
        if node.parent is not None:
            parent = placed.nodes[node.parent]
            out.append(
                f'<line x1="{parent.x:.1f}" y1="{parent.y + parent.height / 2:.1f}" '
                f'x2="{node.x:.1f}" y2="{node.y - node.height / 2:.1f}"/>'
            )
    out.append("</g>")
    out.append(f"<g font-family={quoteattr(FONT_FAMILY)} text-anchor=\"middle\" dominant-baseline=\"central\">")
    for node in placed.nodes:
        style = style_of(node.node)
        paint = f'fill="{style.fill}" stroke="{style.outline}" stroke-width="{2 if style.bold else 1.2}"'
        if style.dashed:
            paint += ' stroke-dasharray="4 3"'
        if style.shape == "box":
            out.append(
                f'<rect x="{node.x - node.width / 2:.1f}" y="{node.y - node.height / 2:.1f}" '
                f'width="{node.width:.1f}" height="{node.height:.1f}" {paint}/>'
            )
            size, weight = MARK_SIZE, ' font-weight="bold"'
        else:
            out.append(
                f'<ellipse cx="{node.x:.1f}" cy="{node.y:.1f}" rx="{node.width / 2:.1f}" '
                f'ry="{node.height / 2:.1f}" {paint}/>'
            )
            size, weight = LABEL_SIZE, ""
        out.append(
            f'<text x="{node.x:.1f}" y="{node.y:.1f}" font-size="{size}"{weight}>{escape(node.label)}</text>'
        )
    out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"
