"""Smaller versions of a tree: every way to remove one node.

The racing search's final simplification scores these on common episodes and keeps a
removal whenever the mean does not drop; validity is left to the caller's checker.
"""

from __future__ import annotations

from evobt.genome.spans import subtree_end
from evobt.genome.tokens import UP, Tree, is_control


def removals(tree: Tree) -> list[Tree]:
    """Distinct trees with one node fewer: a leaf dropped, a control node dissolved (its
    children join its parent), or a whole subtree dropped. Some may break the rules."""
    found: dict[Tree, None] = {}
    for start, token in enumerate(tree):
        if token == UP:
            continue
        end = subtree_end(tree, start)
        if is_control(token):
            found[tree[:start] + tree[start + 1 : end - 1] + tree[end:]] = None
        if start > 0:
            found[tree[:start] + tree[end:]] = None
    found.pop(tree, None)
    found.pop((), None)
    return list(found)
