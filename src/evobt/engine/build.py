"""Turning a token tuple into a tree of engine nodes."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

from evobt.engine.nodes import Behavior, Fallback, Leaf, Node
from evobt.engine.nodes import Sequence as SequenceNode
from evobt.genome.spans import fold_tree
from evobt.genome.tokens import SEQUENCE, UP, is_control

LeafFactory = Callable[[str], Behavior]

# Frames a tick needs beyond one per nesting level (leaf, behavior, transition, caller).
_RECURSION_HEADROOM = 1000


def build_tree(tree: Sequence[str], make_behavior: LeafFactory) -> Node:
    """Build the node tree of a well-formed token tuple; each leaf gets a fresh behavior.

    Ticking and halting recurse once per nesting level, so the interpreter's recursion
    limit is raised (never lowered) to fit the tree: any well-formed tree can be run.
    """
    root = fold_tree(
        tree,
        lambda token: Leaf(make_behavior(token)),
        lambda kind, children: SequenceNode(children) if kind == SEQUENCE else Fallback(children),
    )
    depth = _nesting_depth(tree)
    needed = 2 * depth + _RECURSION_HEADROOM
    if sys.getrecursionlimit() < needed:
        sys.setrecursionlimit(needed)
    return root


def _nesting_depth(tree: Sequence[str]) -> int:
    depth = deepest = 0
    for token in tree:
        if is_control(token):
            depth += 1
            deepest = max(deepest, depth)
        elif token == UP:
            depth -= 1
    return deepest
