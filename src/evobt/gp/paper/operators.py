"""Variation operators of the paper's GP: random trees, mutation, subtree crossover.

Every operator makes one attempt and returns a tree that the :class:`StructureChecker`
accepts, or ``None``; callers retry, and never see an invalid tree. Trees are tuples of
tokens, so edits are slices and a tree is its own cache key.

Mutation kinds (paper section III-A):
Positions are drawn over all tokens, brackets included, as in the authors' code.

- *change*: a node becomes another node. Leaf to leaf and control to control swap the
  token; control to leaf puts the leaf in the control node's place and hands its
  children to its parent; leaf to control wraps the old leaf with a new random
  sibling (a condition stays first, an action stays last). At a ``)``, the bracket
  moves by one sibling: its node adopts the next sibling or gives up its last child.
- *add*: a new leaf goes in at a random place among some node's children; a new
  control node adopts a random run of consecutive siblings (or the whole tree).
- *delete*: a leaf disappears; a control node disappears and its children join its
  parent; a ``)`` disappears and its node adopts all its later siblings.
An added or changed node is a control node with probability ``control_probability``;
a new leaf is a condition with probability ``condition_probability``.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.genome.tokens import CONTROL_TOKENS, FALLBACK, SEQUENCE, UP, Tree
from evobt.gp.structure import StructureChecker
from evobt.rng import RandomStream

CHANGE, ADD, DELETE = "change", "add", "delete"
_CACHE_LIMIT = 4096


class TreeInfo:
    """Where each node's subtree ends and what kind its parent is: computed once per tree."""

    __slots__ = ("ends", "nodes", "openers", "parents")

    def __init__(self, tree: Tree) -> None:
        size = len(tree)
        self.ends = [0] * size
        self.parents = [-1] * size
        self.openers = [-1] * size
        self.nodes: list[int] = []
        stack: list[int] = []
        for index, token in enumerate(tree):
            if token == UP:
                opener = stack.pop()
                self.ends[opener] = index + 1
                self.openers[index] = opener
                self.ends[index] = index + 1
                self.parents[index] = opener
                continue
            self.nodes.append(index)
            self.parents[index] = stack[-1] if stack else -1
            if token in (SEQUENCE, FALLBACK):
                stack.append(index)
            else:
                self.ends[index] = index + 1


class Operators:
    """The GP's operators over one pool of leaves, drawing from one random generator."""

    def __init__(
        self,
        conditions: Sequence[str],
        actions: Sequence[str],
        rng: RandomStream,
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
        self._infos: dict[Tree, TreeInfo] = {}

    def info(self, tree: Tree) -> TreeInfo:
        found = self._infos.get(tree)
        if found is None:
            if len(self._infos) >= _CACHE_LIMIT:
                self._infos.clear()
            found = self._infos[tree] = TreeInfo(tree)
        return found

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
        info = self.info(tree)
        index = self.rng.below(len(tree))
        old = tree[index]
        if old == UP:
            return self._shift_bracket(tree, info, index)
        new = self.random_node()
        old_is_control = old in (SEQUENCE, FALLBACK)
        new_is_control = new in (SEQUENCE, FALLBACK)
        if old_is_control == new_is_control:
            return tree[:index] + (new,) + tree[index + 1 :]
        if old_is_control:
            end = info.ends[index]
            return tree[:index] + (new,) + tree[index + 1 : end - 1] + tree[end:]
        if old in self.checker.conditions:
            wrapped = (new, old, self.rng.choice(self.actions), UP)
        else:
            wrapped = (new, self.random_leaf(), old, UP)
        return tree[:index] + wrapped + tree[index + 1 :]

    def _shift_bracket(self, tree: Tree, info: TreeInfo, close: int) -> Tree | None:
        """Move the ``)`` at ``close`` by one sibling: its node adopts its next sibling or
        hands its last child to its parent."""
        opener = info.openers[close]
        if opener == 0:
            return None
        if self.rng.random() < 0.5:
            if tree[close + 1] == UP:
                return None
            sibling_end = info.ends[close + 1]
            return tree[:close] + tree[close + 1 : sibling_end] + (UP,) + tree[sibling_end:]
        last_child = close - 1 if tree[close - 1] != UP else info.openers[close - 1]
        if last_child == opener + 1:
            return None
        return tree[:last_child] + (UP,) + tree[last_child:close] + tree[close + 1 :]

    def _add(self, tree: Tree) -> Tree | None:
        new = self.random_node()
        if new != SEQUENCE and new != FALLBACK:
            if len(tree) == 1:
                return (self.rng.choice(CONTROL_TOKENS), new, tree[0], UP)
            slot = 1 + self.rng.below(len(tree) - 1)
            return tree[:slot] + (new,) + tree[slot:]
        info = self.info(tree)
        index = self.rng.choice(info.nodes)
        if index == 0:
            return (new,) + tree + (UP,)
        ends = [info.ends[index]]
        while tree[ends[-1]] != UP:
            ends.append(info.ends[ends[-1]])
        end = self.rng.choice(ends)
        return tree[:index] + (new,) + tree[index:end] + (UP,) + tree[end:]

    def _delete(self, tree: Tree) -> Tree | None:
        if len(tree) == 1:
            return None
        info = self.info(tree)
        index = self.rng.below(len(tree))
        token = tree[index]
        if token == UP:
            return self._release_bracket(tree, info, index)
        if token in (SEQUENCE, FALLBACK):
            end = info.ends[index]
            return tree[:index] + tree[index + 1 : end - 1] + tree[end:]
        return tree[:index] + tree[index + 1 :]

    def _release_bracket(self, tree: Tree, info: TreeInfo, close: int) -> Tree | None:
        """Delete a ``)``: its node adopts all its later siblings."""
        opener = info.openers[close]
        if opener == 0:
            return None
        parent_close = info.ends[info.parents[opener]] - 1
        if parent_close == close + 1:
            return None
        return tree[:close] + tree[close + 1 : parent_close] + (UP,) + tree[parent_close:]

    # ----- crossover -----

    def crossover(self, first: Tree, second: Tree) -> tuple[Tree, Tree] | None:
        """Swap a random subtree of each parent (never the roots): two valid trees, or None.

        Both parents are valid, so only the seams need checking: the kind of a moved
        control node against its new parent, and a moved condition against its new
        neighbours and the last-child rule.
        """
        first_info = self.info(first)
        second_info = self.info(second)
        if len(first_info.nodes) < 2 or len(second_info.nodes) < 2:
            return None
        rng = self.rng
        i = first_info.nodes[1 + rng.below(len(first_info.nodes) - 1)]
        j = second_info.nodes[1 + rng.below(len(second_info.nodes) - 1)]
        i_end = first_info.ends[i]
        j_end = second_info.ends[j]
        if not (
            self._fits(first, i, i_end, first[first_info.parents[i]], second[j])
            and self._fits(second, j, j_end, second[second_info.parents[j]], first[i])
        ):
            return None
        child_a = first[:i] + second[j:j_end] + first[i_end:]
        child_b = second[:j] + first[i:i_end] + second[j_end:]
        return child_a, child_b

    def _fits(self, host: Tree, start: int, end: int, parent_kind: str, head: str) -> bool:
        """Whether a subtree with root token ``head`` may replace ``host[start:end]``."""
        if head in (SEQUENCE, FALLBACK):
            return head != parent_kind
        if head in self.checker.conditions:
            following = host[end]
            return following != UP and following != head and host[start - 1] != head
        return True
