"""Turning a token tuple into a tree of engine nodes."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from evobt.engine.nodes import Behavior, Fallback, Leaf, Node
from evobt.engine.nodes import Sequence as SequenceNode
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP

LeafFactory = Callable[[str], Behavior]


def build_tree(tree: Sequence[str], make_behavior: LeafFactory) -> Node:
    """Build the node tree of a well-formed token tuple; each leaf gets a fresh behavior."""
    stack: list[tuple[str, list[Node]]] = []
    root: Node | None = None
    for token in tree:
        if token == SEQUENCE or token == FALLBACK:
            stack.append((token, []))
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
    return root
