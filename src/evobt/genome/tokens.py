"""The token alphabet of behavior trees and the vocabulary of a task.

A tree is a tuple of strings in prefix order: ``s(`` opens a reactive Sequence, ``f(``
opens a reactive Fallback, ``)`` closes the innermost open control node, and every other
token is a leaf. Leaves ending in ``?`` are conditions; the rest are actions. The
vocabulary says which leaves exist, so that a typo is caught before any work starts.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

SEQUENCE = "s("
FALLBACK = "f("
UP = ")"
CONTROL_TOKENS = (SEQUENCE, FALLBACK)

Tree = tuple[str, ...]


def is_control(token: str) -> bool:
    return token in CONTROL_TOKENS


def is_condition_name(token: str) -> bool:
    """Conditions are named with a trailing ``?``; they never return RUNNING."""
    return token.endswith("?")


@dataclass(frozen=True)
class Vocabulary:
    """The leaves a task knows: conditions (``...?``) and actions."""

    conditions: tuple[str, ...]
    actions: tuple[str, ...]

    def __post_init__(self) -> None:
        for name in self.conditions:
            if not is_condition_name(name):
                raise ValueError(f"condition {name!r} must end with '?'")
        for name in self.actions:
            if is_condition_name(name):
                raise ValueError(f"action {name!r} must not end with '?'")
        for name in self.conditions + self.actions:
            if not name or any(c.isspace() for c in name) or name in (SEQUENCE, FALLBACK, UP):
                raise ValueError(f"{name!r} cannot be a leaf name")
        if len(set(self.conditions + self.actions)) != len(self.conditions) + len(self.actions):
            raise ValueError("leaf names must be unique")

    @property
    def leaves(self) -> tuple[str, ...]:
        return self.conditions + self.actions

    def knows(self, token: str) -> bool:
        return is_control(token) or token == UP or token in self._leaf_set

    def is_condition(self, token: str) -> bool:
        return token in self._condition_set

    def is_action(self, token: str) -> bool:
        return token in self._action_set

    @property
    def _leaf_set(self) -> frozenset[str]:
        return self._condition_set | self._action_set

    @property
    def _condition_set(self) -> frozenset[str]:
        return _frozen(self.conditions)

    @property
    def _action_set(self) -> frozenset[str]:
        return _frozen(self.actions)

    def restricted(self, tokens: Iterable[str]) -> Vocabulary:
        """The sub-vocabulary of the given leaves, in this vocabulary's order."""
        wanted = set(tokens)
        return Vocabulary(
            tuple(c for c in self.conditions if c in wanted),
            tuple(a for a in self.actions if a in wanted),
        )


_FROZEN_CACHE: dict[tuple[str, ...], frozenset[str]] = {}


def _frozen(names: tuple[str, ...]) -> frozenset[str]:
    found = _FROZEN_CACHE.get(names)
    if found is None:
        found = _FROZEN_CACHE[names] = frozenset(names)
    return found


def tree_length(tree: Iterable[str]) -> int:
    """Number of nodes: every token but ``)``."""
    return sum(1 for token in tree if token != UP)
