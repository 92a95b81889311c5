"""A tidy top-down layout of a tree, in pixels, for drawing without Graphviz.

Subtrees are packed side by side as close as their contours allow (the idea of
Reingold and Tilford): for each depth below a node, the leftmost and rightmost extent
of its subtree is known, and each next child is moved just far enough right that no
row of it comes closer than a gap to the children before it. A parent sits centred over
its first and last child; rows are the depths. Nothing overlaps, children keep their
tick order, and it runs without recursion, so a tree of any depth can be laid out.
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
    # Bottom-up (in prefix order every child comes after its parent): each child's offset
    # from its parent's centre, and each subtree's contour, per depth (left, right) relative
    # to its own centre.
    offsets = [0.0] * len(order)
    contours: list[list[tuple[float, float]] | None] = [None] * len(order)
    for index in range(len(order) - 1, -1, -1):
        own = (-widths[index] / 2, widths[index] / 2)
        kids = children[index]
        if not kids:
            contours[index] = [own]
            continue
        merged: list[tuple[float, float]] = []
        positions: list[float] = []
        for k in kids:
            contour = contours[k]
            assert contour is not None
            shift = 0.0
            if merged:
                shift = max(merged[d][1] + SIBLING_GAP - contour[d][0] for d in range(min(len(merged), len(contour))))
            positions.append(shift)
            for d, (left, right) in enumerate(contour):
                if d < len(merged):
                    merged[d] = (min(merged[d][0], left + shift), max(merged[d][1], right + shift))
                else:
                    merged.append((left + shift, right + shift))
            contours[k] = None  # no longer needed
        centre = (positions[0] + positions[-1]) / 2
        for k, position in zip(kids, positions, strict=True):
            offsets[k] = position - centre
        contours[index] = [own] + [(left - centre, right - centre) for left, right in merged]
    # Top-down: absolute centres.
    centres = [0.0] * len(order)
    for index in range(1, len(order)):
        parent = parents[index]
        assert parent is not None
        centres[index] = centres[parent] + offsets[index]
    root_contour = contours[0]
    assert root_contour is not None
    leftmost = min(left for left, _right in root_contour)
    rightmost = max(right for _left, right in root_contour)
    centres = [centre - leftmost + MARGIN for centre in centres]

    row_height = NODE_HEIGHT + ROW_GAP
    placed = [
        Placed(node, label_of(node), centres[i], MARGIN + depths[i] * row_height + NODE_HEIGHT / 2, widths[i],
               NODE_HEIGHT, parents[i])
        for i, node in enumerate(order)
    ]  # fmt: skip
    height = 2 * MARGIN + (max(depths) + 1) * row_height - ROW_GAP
    return Layout(placed, rightmost - leftmost + 2 * MARGIN, height)
