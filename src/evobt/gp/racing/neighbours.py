"""The trees one edit away from a tree, for the final local search (:mod:`evobt.gp.racing.polish`).

The GP reaches a good tree by random steps; the last point or two of fitness often sits
one edit away (a node that should stand elsewhere, one leaf too many or the wrong one),
and a random step rarely hits that edit. Listing every such edit lets them all be tried
on the same episodes. The edits:

- *remove* a node (:func:`evobt.gp.racing.simplify.removals`);
- *replace* a leaf with another leaf of the pool;
- *insert* a leaf of the pool among the children of a control node, at any place;
- *move* a subtree (a leaf or a whole branch) to any other place among any node's children;
- *swap* two neighbouring children of a control node.

Two more kinds change more than one node at once, so a search that lists them (polishing,
when one edit no longer helps; the repair in a detailed simulator) lists them apart:
:func:`guarded_branches` adds a condition and an action in a new branch, and
:func:`relocations` puts an action that stands at several places at one place instead.

Validity is left to the caller's checker, as for removals.
"""

from __future__ import annotations

from collections.abc import Sequence
from itertools import pairwise

from evobt.genome.spans import child_starts, subtree_end
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree, is_control
from evobt.gp.racing.simplify import removals


def _control_slots(tree: Tree) -> list[tuple[int, list[int]]]:
    """Each control node with the indices where a new child of it can go: before each of
    its children, and before its closing bracket."""
    return [
        (index, [*child_starts(tree, index), subtree_end(tree, index) - 1])
        for index, token in enumerate(tree)
        if is_control(token)
    ]


def _slots(tree: Tree) -> list[int]:
    """Every index where a new child can go, control node by control node."""
    return [slot for _, slots in _control_slots(tree) for slot in slots]


def _leaves(tree: Tree) -> list[int]:
    return [index for index, token in enumerate(tree) if token != UP and not is_control(token)]


def replacements(tree: Tree, leaves: Sequence[str]) -> list[Tree]:
    """Each leaf of ``tree`` in turn replaced by each other leaf of ``leaves``."""
    return [
        tree[:index] + (leaf,) + tree[index + 1 :] for index in _leaves(tree) for leaf in leaves if leaf != tree[index]
    ]


def insertions(tree: Tree, leaves: Sequence[str]) -> list[Tree]:
    """Each leaf of ``leaves`` inserted at each child slot of ``tree``."""
    return [tree[:slot] + (leaf,) + tree[slot:] for slot in _slots(tree) for leaf in leaves]


def moves(tree: Tree) -> list[Tree]:
    """Each subtree below the root taken out and put back at each other child slot."""
    found = []
    for start, token in enumerate(tree):
        if start == 0 or token == UP:
            continue
        end = subtree_end(tree, start)
        piece = tree[start:end]
        rest = tree[:start] + tree[end:]
        found.extend(rest[:slot] + piece + rest[slot:] for slot in _slots(rest))
    return found


def swaps(tree: Tree) -> list[Tree]:
    """Each pair of neighbouring children of a control node exchanged."""
    found = []
    for index, token in enumerate(tree):
        if not is_control(token):
            continue
        starts = child_starts(tree, index)
        for first, second in pairwise(starts):
            middle = subtree_end(tree, second)
            found.append(tree[:first] + tree[second:middle] + tree[first:second] + tree[middle:])
    return found


def guarded_branches(tree: Tree, conditions: Sequence[str], actions: Sequence[str]) -> list[Tree]:
    """Each guarded action inserted at each child slot of ``tree``: under a Fallback
    ``s( c a )`` (do ``a`` when ``c`` holds), under a Sequence ``f( c a )`` (do ``a``
    unless ``c`` holds), for every condition ``c`` and action ``a``.

    Why: the branches that make a tree handle one more case ("if table 1 was searched, go
    to table 2") are of this shape; the one-leaf edits reach them only through a
    half-built branch that scores worse, so a local search never crosses to them.
    """
    found = []
    for index, slots in _control_slots(tree):
        kind = SEQUENCE if tree[index] == FALLBACK else FALLBACK
        branches = [(kind, condition, action, UP) for condition in conditions for action in actions]
        for slot in slots:
            found.extend(tree[:slot] + branch + tree[slot:] for branch in branches)
    return found


def relocations(tree: Tree) -> list[Tree]:
    """Each leaf that stands at two places or more taken out everywhere and put back once,
    at each child slot of what is left.

    Why: each copy of an action runs where a tick reaches it, and where an action runs is
    what a detailed simulator may punish (a second ``localise`` started with a cube in
    hand). Taking it to the one place where it is safe takes moving one copy and removing
    the others; each of those steps alone most often scores worse, so a search of single
    edits does not get there.
    """
    found: dict[Tree, None] = {}
    leaves = [tree[index] for index in _leaves(tree)]
    for token in dict.fromkeys(leaf for leaf in leaves if leaves.count(leaf) > 1):
        rest = _without(tree, token)
        if rest is None:
            continue
        found.update(dict.fromkeys(rest[:slot] + (token,) + rest[slot:] for slot in _slots(rest)))
    found.pop(tree, None)
    return list(found)


def _without(tree: Tree, token: str) -> Tree | None:
    """``tree`` with every leaf ``token`` taken out, and every control node that leaves
    empty; None when nothing is left."""
    kept: list[str] = []
    for other in tree:
        if other == token:
            continue
        if other == UP and kept and is_control(kept[-1]):
            kept.pop()  # a node whose children all went goes too
            continue
        kept.append(other)
    return tuple(kept) or None


def neighbours(tree: Tree, leaves: Sequence[str]) -> list[Tree]:
    """Distinct trees one edit from ``tree`` (itself excluded), in a fixed order: removals,
    replacements, insertions, moves, swaps. Some may break the structural rules."""
    found = dict.fromkeys(removals(tree))
    for group in (replacements(tree, leaves), insertions(tree, leaves), moves(tree), swaps(tree)):
        found.update(dict.fromkeys(group))
    found.pop(tree, None)
    return list(found)
