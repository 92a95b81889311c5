"""Reactive control nodes without memory, and the leaf that wraps a behavior.

The semantics are those of the paper's engine (py_trees 0.6 Selector and the authors'
reactive Sequence), quirks included:

- a control node ticks its children left to right on every tick and returns at the
  first child that is RUNNING or that decides it (FAILURE for a Sequence, SUCCESS for a
  Fallback); when all children pass, it returns the other result;
- when it returns because of a child other than the one it returned because of on its
  previous tick, it halts every later sibling that is not INVALID;
- a control node that runs out of children records its last child as that child;
- halting a control node halts all its children and forgets that child; halting a
  leaf only sets its status to INVALID (the behavior keeps its memory).
"""

from __future__ import annotations

from typing import Protocol

from evobt.engine.status import Status


class Behavior(Protocol):
    """What a leaf does. ``initialise`` runs when the leaf is ticked while not RUNNING."""

    def initialise(self) -> None: ...

    def update(self) -> Status: ...


class Node(Protocol):
    status: Status

    def tick(self) -> Status: ...

    def halt(self) -> None: ...


class Leaf:
    """A condition or an action: the engine's view of a :class:`Behavior`."""

    __slots__ = ("behavior", "status")

    def __init__(self, behavior: Behavior) -> None:
        self.behavior = behavior
        self.status = Status.INVALID

    def tick(self) -> Status:
        if self.status != Status.RUNNING:
            self.behavior.initialise()
        self.status = self.behavior.update()
        return self.status

    def halt(self) -> None:
        self.status = Status.INVALID


class ControlNode:
    """Shared logic of the reactive Sequence and Fallback."""

    __slots__ = ("children", "previous", "status")
    decisive: Status
    exhausted: Status

    def __init__(self, children: list[Node]) -> None:
        if not children:
            raise ValueError("a control node needs at least one child")
        self.children = children
        self.previous: Node | None = None
        self.status = Status.INVALID

    def tick(self) -> Status:
        previous = self.previous
        for position, child in enumerate(self.children):
            result = child.tick()
            if result == Status.RUNNING or result == self.decisive:
                self.previous = child
                self.status = result
                if child is not previous:
                    for sibling in self.children[position + 1 :]:
                        if sibling.status != Status.INVALID:
                            sibling.halt()
                return result
        self.previous = self.children[-1]
        self.status = self.exhausted
        return self.status

    def halt(self) -> None:
        self.previous = None
        for child in self.children:
            child.halt()
        self.status = Status.INVALID


class Sequence(ControlNode):
    """Succeeds when every child succeeds; stops at the first that fails or runs."""

    __slots__ = ()
    decisive = Status.FAILURE
    exhausted = Status.SUCCESS


class Fallback(ControlNode):
    """Fails when every child fails; stops at the first that succeeds or runs."""

    __slots__ = ()
    decisive = Status.SUCCESS
    exhausted = Status.FAILURE
