"""The tree as a Graphviz DOT graph in the paper's figure style (see :mod:`style`)."""

from __future__ import annotations

from collections.abc import Sequence

from evobt.export.nested import TreeNode, nest
from evobt.export.style import EDGE_COLOUR, label_of, style_of


def _quoted(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _attributes(node: TreeNode) -> str:
    style = style_of(node)
    parts = [
        f"label={_quoted(label_of(node))}",
        f"shape={style.shape}",
        "style=" + _quoted("filled,dashed" if style.dashed else "filled"),
        f"fillcolor={_quoted(style.fill)}",
        f"color={_quoted(style.outline)}",
    ]
    if style.bold:
        parts += ['fontname="DejaVu Sans Bold"', "fontsize=16", "width=0.45", "height=0.4", "fixedsize=true"]
    return ", ".join(parts)


def to_dot(tree: Sequence[str], name: str = "behavior_tree") -> str:
    """DOT source; ``ordering=out`` keeps children left to right in tick order."""
    lines = [
        f"digraph {_quoted(name)} {{",
        "  graph [ordering=out, nodesep=0.2, ranksep=0.35, bgcolor=white];",
        '  node [fontname="DejaVu Sans", fontsize=12, height=0.35, margin="0.08,0.02"];',
        f'  edge [arrowhead=none, color="{EDGE_COLOUR}"];',
    ]
    numbers: dict[int, int] = {}
    pending: list[TreeNode] = [nest(tree)]
    edges: list[str] = []
    while pending:
        node = pending.pop()
        number = numbers.setdefault(id(node), len(numbers))
        lines.append(f"  n{number} [{_attributes(node)}];")
        for child in node.children:
            edges.append(f"  n{number} -> n{numbers.setdefault(id(child), len(numbers))};")
        pending.extend(reversed(node.children))
    return "\n".join(lines + edges + ["}"]) + "\n"
