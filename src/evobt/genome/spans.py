"""Where subtrees start and end in a token tuple (for operators and engines)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TypeVar

from evobt.genome.tokens import UP, is_control

T = TypeVar("T")


def subtree_end(tree: Sequence[str], start: int) -> int:
    """Index just past the subtree that starts at ``start``."""
    if not is_control(tree[start]):
        return start + 1
    depth = 0
    for index in range(start, len(tree)):
        token = tree[index]
        if is_control(token):
            depth += 1
        elif token == UP:
            depth -= 1
            if depth == 0:
                return index + 1
    raise ValueError("unbalanced tree")


def child_starts(tree: Sequence[str], parent: int) -> list[int]:
    """Start indices of the children of the control node at ``parent``."""
    starts = []
    index = parent + 1
    while tree[index] != UP:
        starts.append(index)
        index = subtree_end(tree, index)
    return starts


def parent_of(tree: Sequence[str], index: int) -> int | None:
    """Index of the control node whose child starts at ``index`` (None for the root)."""
    depth = 0
    for position in range(index - 1, -1, -1):
        token = tree[position]
        if token == UP:
            depth += 1
        elif is_control(token):
            if depth == 0:
                return position
            depth -= 1
    return None


def fold_tree(
    tree: Sequence[str],
    leaf: Callable[[str], T],
    control: Callable[[str, list[T]], T],
) -> T:
    """Build anything tree-shaped from a well-formed token tuple, bottom up and in token
    order: ``leaf(token)`` for each leaf, ``control(kind, children)`` when a control node
    closes (``kind`` is ``s(`` or ``f(``). Engines, exporters and drawers share it."""
    stack: list[tuple[str, list[T]]] = []
    root: list[T] = []
    for token in tree:
        if is_control(token):
            stack.append((token, []))
            continue
        if token == UP:
            kind, children = stack.pop()
            node = control(kind, children)
        else:
            node = leaf(token)
        (stack[-1][1] if stack else root).append(node)
    if len(root) != 1 or stack:
        raise ValueError("not a well-formed tree")
    return root[0]
