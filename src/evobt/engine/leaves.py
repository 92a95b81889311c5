"""Ready-made leaf behaviors any task can use."""

from __future__ import annotations

from collections.abc import Callable

from evobt.engine.status import Status


class Condition:
    """A leaf that answers a yes/no question about the world afresh at every tick;
    never RUNNING."""

    __slots__ = ("check",)

    def __init__(self, check: Callable[[], bool]) -> None:
        self.check = check

    def initialise(self) -> None:
        pass

    def update(self) -> Status:
        return Status.SUCCESS if self.check() else Status.FAILURE
