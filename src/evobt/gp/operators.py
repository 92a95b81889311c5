"""Variation operators of the paper's GP: random trees, mutation, subtree crossover.

Every operator makes one attempt and returns a tree that the :class:`StructureChecker`
accepts, or ``None``; callers retry, and never see an invalid tree. Trees are tuples of
tokens, so edits are slices and a tree is its own cache key.

Mutation kinds (paper section III-A):
- *change*: a node becomes another node. Leaf to leaf and control to control swap the
  token; control to leaf puts the leaf in the control node's place and hands its
  children to its parent; leaf to control wraps the old leaf with a new random
  sibling (a condition stays first, an action stays last).
- *add*: a new leaf goes in at a random place among some node's children; a new
  control node adopts a random run of consecutive siblings (or the whole tree).
- *delete*: a leaf disappears; a control node disappears and its children join its
  parent.
An added or changed node is a control node with probability ``control_probability``;
a new leaf is a condition with probability ``condition_probability``.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

from evobt.genome.tokens import CONTROL_TOKENS, FALLBACK, SEQUENCE, UP, Tree
from evobt.gp.structure import StructureChecker

CHANGE, ADD, DELETE = "change", "add", "delete"


def _subtree_end(tree: Tree, start: int) -> int:
    token = tree[start]
    if token != SEQUENCE and token != FALLBACK:
        return start + 1
    depth = 0
    for index in range(start, len(tree)):
        token = tree[index]
        if token in (SEQUENCE, FALLBACK):
            depth += 1
        elif token == UP:
            depth -= 1
            if depth == 0:
                return index + 1
    raise ValueError("unbalanced tree")


def _node_positions(tree: Tree) -> list[int]:
    return [index for index, token in enumerate(tree) if token != UP]


class Operators:
    """The GP's operators over one pool of leaves, drawing from one random generator."""

    def __init__(
        self,
        conditions: Sequence[str],
        actions: Sequence[str],
        rng: random.Random,
        *,
        control_probability: float = 0.5,
        condition_probability: float = 0.3,
    ) -> None:
        if not actions:
            raise ValueError("a pool needs at least one action")
        self.conditions = tuple(conditions)
        self.actions = tuple(actions)
        self.rng = rng
        self.control_probability = control_probability
        self.condition_probability = condition_probability if self.conditions else 0.0
        self.checker = StructureChecker(self.conditions, self.actions)

    # ----- random material -----

    def random_leaf(self) -> str:
        if self.rng.random() < self.condition_probability:
            return self.rng.choice(self.conditions)
        return self.rng.choice(self.actions)

    def random_node(self) -> str:
        if self.rng.random() < self.control_probability:
            return self.rng.choice(CONTROL_TOKENS)
        return self.random_leaf()

    def random_tree(self, length: int) -> Tree:
        """A random valid tree of ``length`` nodes: a root with a random nesting of leaves."""
        if length < 1:
            raise ValueError("length must be at least 1")
        while True:
            if length == 1:
                return (self.rng.choice(self.actions),)
            tree = self._grow(length)
            if self.checker.is_valid(tree):
                return tree

    def _grow(self, length: int) -> Tree:
        root = self.rng.choice(CONTROL_TOKENS)
        tokens = [root]
        open_kinds = [root]
        remaining = length - 1
        while remaining > 0:
            can_open = remaining >= 2
            if can_open and self.rng.random() < self.control_probability / 2:
                kind = SEQUENCE if open_kinds[-1] == FALLBACK else FALLBACK
                tokens.append(kind)
                open_kinds.append(kind)
            else:
                leaf = self.rng.choice(self.actions) if remaining == 1 else self.random_leaf()
                tokens.append(leaf)
                if len(open_kinds) > 1 and self.rng.random() < 0.3 and not leaf.endswith("?"):
                    tokens.append(UP)
                    open_kinds.pop()
            remaining -= 1
        tokens.extend(UP for _ in open_kinds)
        return tuple(tokens)

    # ----- mutation -----

    def mutate(self, tree: Tree, kind: str) -> Tree | None:
        """One mutation of ``kind``: a valid tree other than ``tree``, or None."""
        edit = {CHANGE: self._change, ADD: self._add, DELETE: self._delete}[kind]
        candidate = edit(tree)
        if candidate is not None and candidate != tree and self.checker.is_valid(candidate):
            return candidate
        return None

    def _change(self, tree: Tree) -> Tree | None:
        index = self.rng.choice(_node_positions(tree))
        old = tree[index]
        new = self.random_node()
        old_is_control = old in (SEQUENCE, FALLBACK)
        new_is_control = new in (SEQUENCE, FALLBACK)
        if old_is_control == new_is_control:
            return tree[:index] + (new,) + tree[index + 1 :]
        if old_is_control:
            end = _subtree_end(tree, index)
            return tree[:index] + (new,) + tree[index + 1 : end - 1] + tree[end:]
        if old in self.checker.conditions:
            wrapped = (new, old, self.rng.choice(self.actions), UP)
        else:
            wrapped = (new, self.random_leaf(), old, UP)
        return tree[:index] + wrapped + tree[index + 1 :]

    def _add(self, tree: Tree) -> Tree | None:
        new = self.random_node()
        if new != SEQUENCE and new != FALLBACK:
            if len(tree) == 1:
                return (self.rng.choice(CONTROL_TOKENS), new, tree[0], UP)
            slot = self.rng.randrange(1, len(tree))
            return tree[:slot] + (new,) + tree[slot:]
        index = self.rng.choice(_node_positions(tree))
        if index == 0:
            return (new,) + tree + (UP,)
        last_sibling_end = _subtree_end(tree, index)
        ends = [last_sibling_end]
        while tree[last_sibling_end] != UP:
            last_sibling_end = _subtree_end(tree, last_sibling_end)
            ends.append(last_sibling_end)
        end = self.rng.choice(ends)
        return tree[:index] + (new,) + tree[index:end] + (UP,) + tree[end:]

    def _delete(self, tree: Tree) -> Tree | None:
        if len(tree) == 1:
            return None
        index = self.rng.choice(_node_positions(tree))
        token = tree[index]
        if token in (SEQUENCE, FALLBACK):
            end = _subtree_end(tree, index)
            return tree[:index] + tree[index + 1 : end - 1] + tree[end:]
        return tree[:index] + tree[index + 1 :]

    # ----- crossover -----

    def crossover(self, first: Tree, second: Tree) -> tuple[Tree, Tree] | None:
        """Swap a random subtree of each parent (never the roots): two valid trees, or None."""
        first_nodes = _node_positions(first)[1:]
        second_nodes = _node_positions(second)[1:]
        if not first_nodes or not second_nodes:
            return None
        i = self.rng.choice(first_nodes)
        j = self.rng.choice(second_nodes)
        i_end = _subtree_end(first, i)
        j_end = _subtree_end(second, j)
        child_a = first[:i] + second[j:j_end] + first[i_end:]
        child_b = second[:j] + first[i:i_end] + second[j_end:]
        if self.checker.is_valid(child_a) and self.checker.is_valid(child_b):
            return child_a, child_b
        return None
