"""A tree as nested nodes, for the writers that draw or indent it.

Built and walked without recursion, so a tree of any depth can be drawn or printed.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field

from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, is_condition_name

SEQUENCE_KIND, FALLBACK_KIND, CONDITION_KIND, ACTION_KIND = "sequence", "fallback", "condition", "action"


@dataclass
class TreeNode:
    token: str
    children: list[TreeNode] = field(default_factory=list)

    @property
    def kind(self) -> str:
        if self.token == SEQUENCE:
            return SEQUENCE_KIND
        if self.token == FALLBACK:
            return FALLBACK_KIND
        return CONDITION_KIND if is_condition_name(self.token) else ACTION_KIND


def nest(tree: Sequence[str]) -> TreeNode:
    """The root of a well-formed token tuple."""
    stack: list[TreeNode] = []
    root: TreeNode | None = None
    for token in tree:
        if token == UP:
            stack.pop()
            continue
        node = TreeNode(token)
        if stack:
            stack[-1].children.append(node)
        elif root is None:
            root = node
        else:
            raise ValueError("tokens follow the closed root")
        if token in (SEQUENCE, FALLBACK):
            stack.append(node)
    if root is None or stack:
        raise ValueError("not a well-formed tree")
    return root


def walk(root: TreeNode) -> Iterator[tuple[TreeNode, int, bool]]:
    """``(node, depth, is_last_child)`` in prefix order."""
    pending: list[tuple[TreeNode, int, bool]] = [(root, 0, True)]
    while pending:
        node, depth, last = pending.pop()
        yield node, depth, last
        for index in range(len(node.children) - 1, -1, -1):
            pending.append((node.children[index], depth + 1, index == len(node.children) - 1))
