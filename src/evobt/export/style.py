"""The look of the paper's tree figures, shared by the DOT, SVG and PNG writers.

Control nodes are boxes marked ``→`` (Sequence) and ``?`` (Fallback); actions and
conditions are ovals labelled with their token, told apart by colour and outline
(conditions: pale yellow with a dashed outline; actions: pale green, solid).
"""

from __future__ import annotations

from dataclasses import dataclass

from evobt.export.nested import ACTION_KIND, CONDITION_KIND, FALLBACK_KIND, SEQUENCE_KIND, TreeNode


@dataclass(frozen=True)
class NodeStyle:
    shape: str  # "box" or "ellipse"
    fill: str
    outline: str
    dashed: bool
    bold: bool


STYLES = {
    SEQUENCE_KIND: NodeStyle("box", "#ffffff", "#000000", False, True),
    FALLBACK_KIND: NodeStyle("box", "#ffffff", "#000000", False, True),
    ACTION_KIND: NodeStyle("ellipse", "#cfe8c8", "#2f6b2f", False, False),
    CONDITION_KIND: NodeStyle("ellipse", "#fdecb6", "#8a6d00", True, False),
}
CONTROL_MARKS = {SEQUENCE_KIND: "→", FALLBACK_KIND: "?"}
EDGE_COLOUR = "#000000"
FONT_FAMILY = "DejaVu Sans, Verdana, Arial, sans-serif"


def label_of(node: TreeNode) -> str:
    return CONTROL_MARKS.get(node.kind, node.token)


def style_of(node: TreeNode) -> NodeStyle:
    return STYLES[node.kind]
