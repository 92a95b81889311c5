"""The tree as indented unicode text, for ``evobt show``.

Control nodes carry the paper's marks, ``→`` for a Sequence and ``?`` for a Fallback;
leaves are their tokens (conditions end in ``?``), each under its parent with box-drawing
branches.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.export.nested import FALLBACK_KIND, SEQUENCE_KIND, nest, walk

CONTROL_LABELS = {SEQUENCE_KIND: "→ Sequence", FALLBACK_KIND: "? Fallback"}


def render_terminal(tree: Sequence[str], ascii_only: bool = False) -> str:
    """One line per node; ``ascii_only`` uses ``|--`` branches and ``->`` for terminals without unicode."""
    tee, corner, bar, blank = ("|-- ", "`-- ", "|   ", "    ") if ascii_only else ("├── ", "└── ", "│   ", "    ")
    lines: list[str] = []
    # prefix[d] is what a line at depth d+1 draws for its ancestor at depth d.
    prefix: list[str] = []
    for node, depth, last in walk(nest(tree)):
        label = CONTROL_LABELS.get(node.kind, node.token)
        if ascii_only:
            label = label.replace("→", "->")
        del prefix[max(depth - 1, 0) :]
        if depth == 0:
            lines.append(label)
        else:
            lines.append("".join(prefix) + (corner if last else tee) + label)
            prefix.append(blank if last else bar)
    return "\n".join(lines) + "\n"
