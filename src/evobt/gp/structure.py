"""A fast yes/no check of the structural rules, for the GP's inner loop.

:func:`evobt.genome.rules.rule_violations` explains what is wrong in words; here only
the verdict matters and it is asked hundreds of thousands of times per run, so the
pool's conditions and actions are fixed once in a :class:`StructureChecker`.
"""

from __future__ import annotations

from collections.abc import Iterable

from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree


class StructureChecker:
    """Decides whether a token tuple is a valid tree over one pool of leaves."""

    __slots__ = ("actions", "conditions")

    def __init__(self, conditions: Iterable[str], actions: Iterable[str]) -> None:
        self.conditions = frozenset(conditions)
        self.actions = frozenset(actions)

    def is_valid(self, tree: Tree) -> bool:
        """Well-formed, every leaf in the pool, and the paper's structural rules kept."""
        size = len(tree)
        if size == 0:
            return False
        first = tree[0]
        if size == 1:
            return first in self.actions or first in self.conditions
        if first != SEQUENCE and first != FALLBACK:
            return False
        conditions = self.conditions
        actions = self.actions
        stack: list[str] = []
        previous = ""
        last = size - 1
        for index, token in enumerate(tree):
            if token in (SEQUENCE, FALLBACK):
                if stack:
                    if stack[-1] == token:
                        return False
                elif index:
                    return False
                stack.append(token)
            elif token == UP:
                if not stack or previous in (SEQUENCE, FALLBACK) or previous in conditions:
                    return False
                stack.pop()
                if not stack and index != last:
                    return False
            elif token in conditions:
                if token == previous or not stack:
                    return False
            elif token not in actions or not stack:
                return False
            previous = token
        return not stack
