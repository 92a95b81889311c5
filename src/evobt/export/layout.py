"""A tidy top-down layout of a tree, in pixels, for drawing without Graphviz.

Each subtree gets a horizontal span as wide as its node or as its children side by
side, whichever is wider; children sit left to right in tick order, centred in their
parent's span, and a parent sits over the middle of its first and last child. Rows are
the depths. Nothing overlaps, and a tree of any depth is laid out without recursion.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from evobt.export.nested import TreeNode, nest, walk
from evobt.export.style import label_of, style_of

MARGIN = 16.0
NODE_HEIGHT = 28.0
CONTROL_WIDTH = 34.0
LEAF_PADDING = 26.0
SIBLING_GAP = 10.0
ROW_GAP = 34.0

TextWidth = Callable[[str], float]


@dataclass(frozen=True)
class Placed:
    """A node with its box: centre (x, y), width and height; ``parent`` indexes the list."""

    node: TreeNode
    label: str
    x: float
    y: float
    width: float
    height: float
    parent: int | None


@dataclass(frozen=True)
class Layout:
    nodes: list[Placed]
    width: float
    height: float


def layout(tree: Sequence[str], text_width: TextWidth) -> Layout:
    """Place every node; ``text_width(label)`` is the drawn width of a label in pixels."""
    order: list[TreeNode] = []
    depths: list[int] = []
    parents: list[int | None] = []
    children: list[list[int]] = []
    index_of: dict[int, int] = {}
    for node, depth, _last in walk(nest(tree)):
        index = len(order)
        index_of[id(node)] = index
        order.append(node)
        depths.append(depth)
        children.append([])
        parents.append(None)
    for index, node in enumerate(order):
        for child in node.children:
            child_index = index_of[id(child)]
            children[index].append(child_index)
            parents[child_index] = index

    widths = [
        CONTROL_WIDTH if style_of(node).shape == "box" else text_width(label_of(node)) + LEAF_PADDING
        for node in order
    ]
    # Spans bottom-up: in prefix order every child comes after its parent.
    spans = list(widths)
    for index in range(len(order) - 1, -1, -1):
        kids = children[index]
        if kids:
            row = sum(spans[k] for k in kids) + SIBLING_GAP * (len(kids) - 1)
            spans[index] = max(widths[index], row)
    # Left edges top-down.
    lefts = [MARGIN] * len(order)
    for index in range(len(order)):
        kids = children[index]
        if kids:
            row = sum(spans[k] for k in kids) + SIBLING_GAP * (len(kids) - 1)
            left = lefts[index] + (spans[index] - row) / 2
            for k in kids:
                lefts[k] = left
                left += spans[k] + SIBLING_GAP
    # Centres bottom-up.
    centres = [0.0] * len(order)
    for index in range(len(order) - 1, -1, -1):
        kids = children[index]
        half = widths[index] / 2
        if kids:
            middle = (centres[kids[0]] + centres[kids[-1]]) / 2
            centres[index] = min(max(middle, lefts[index] + half), lefts[index] + spans[index] - half)
        else:
            centres[index] = lefts[index] + spans[index] / 2

    row_height = NODE_HEIGHT + ROW_GAP
    placed = [
        Placed(node, label_of(node), centres[i], MARGIN + depths[i] * row_height + NODE_HEIGHT / 2, widths[i],
               NODE_HEIGHT, parents[i])
        for i, node in enumerate(order)
    ]  # fmt: skip
    height = 2 * MARGIN + (max(depths) + 1) * row_height - ROW_GAP
    return Layout(placed, spans[0] + 2 * MARGIN, height)
