"""Turning a token tuple into a tree of engine nodes."""

from __future__ import annotations

import sys
from collections.abc import Callable, Sequence

from evobt.engine.nodes import Behavior, Fallback, Leaf, Node
from evobt.engine.nodes import Sequence as SequenceNode
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP

LeafFactory = Callable[[str], Behavior]

# Frames a tick needs beyond one per nesting level (leaf, behavior, transition, caller).
_RECURSION_HEADROOM = 1000


def build_tree(tree: Sequence[str], make_behavior: LeafFactory) -> Node:
    """Build the node tree of a well-formed token tuple; each leaf gets a fresh behavior.

    Ticking and halting recurse once per nesting level, so the interpreter's recursion
    limit is raised (never lowered) to fit the tree: any well-formed tree can be run.
    """
    stack: list[tuple[str, list[Node]]] = []
    root: Node | None = None
    depth = 0
    for token in tree:
        if token in (SEQUENCE, FALLBACK):
            stack.append((token, []))
            depth = max(depth, len(stack))
            continue
        if token == UP:
            kind, children = stack.pop()
            node: Node = SequenceNode(children) if kind == SEQUENCE else Fallback(children)
        else:
            node = Leaf(make_behavior(token))
        if stack:
            stack[-1][1].append(node)
        else:
            root = node
    if root is None or stack:
        raise ValueError("not a well-formed tree")
    needed = 2 * depth + _RECURSION_HEADROOM
    if sys.getrecursionlimit() < needed:
        sys.setrecursionlimit(needed)
    return root
