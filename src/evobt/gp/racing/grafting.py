"""Grafts: mutations that add a small random subtree in one step.

The paper's mutations add one node at a time, so a branch such as "if this holds, do
that instead" (a Fallback around a node, holding a Sequence of a condition and an
action) takes three mutations whose first two change nothing or cost length: a plateau
the search rarely crosses. A graft makes such a branch at once:

- *insert*: a random subtree of 3 to :data:`MAX_GRAFT` nodes goes in among the children
  of a random control node;
- *wrap*: a random node and a random subtree become the two children of a new control
  node, in random order.

Grafts leave the paper's operators untouched; the racing search adds graft offspring to
the paper's offspring (``grafts`` per island and generation).
"""

from __future__ import annotations

from evobt.genome.tokens import CONTROL_TOKENS, FALLBACK, SEQUENCE, UP, Tree
from evobt.gp.paper.operators import Operators

MAX_GRAFT = 4


def _other(kind: str) -> str:
    return SEQUENCE if kind == FALLBACK else FALLBACK


def _subtree(ops: Operators, root_kind: str) -> Tree:
    """A random subtree of 3 to MAX_GRAFT nodes: ``root_kind`` over leaves, the last an action
    (a condition may not end a control node); the caller's checker rejects the rare
    repeated condition."""
    leaves = [ops.random_leaf() for _ in range(1 + ops.rng.below(MAX_GRAFT - 2))]
    return (root_kind, *leaves, ops.rng.choice(ops.actions), UP)


def graft(ops: Operators, tree: Tree) -> Tree | None:
    """One graft (insert or wrap, equally likely): a valid tree other than ``tree``, or None."""
    info = ops.info(tree)
    rng = ops.rng
    if rng.random() < 0.5:
        nodes = [index for index in info.nodes if tree[index] in CONTROL_TOKENS]
        if not nodes:
            return None
        parent = rng.choice(nodes)
        slots = [parent + 1]
        while tree[slots[-1]] != UP:
            slots.append(info.ends[slots[-1]])
        slot = rng.choice(slots)
        piece = _subtree(ops, _other(tree[parent]))
        candidate = tree[:slot] + piece + tree[slot:]
    else:
        index = rng.choice(info.nodes)
        end = info.ends[index]
        parent_kind = tree[info.parents[index]] if index else rng.choice(CONTROL_TOKENS)
        kind = _other(parent_kind) if index else parent_kind
        piece = _subtree(ops, _other(kind))
        node = tree[index:end]
        children = piece + node if rng.random() < 0.5 else node + piece
        candidate = tree[:index] + (kind, *children, UP) + tree[end:]
    if candidate != tree and ops.checker.is_valid(candidate):
        return candidate
    return None
