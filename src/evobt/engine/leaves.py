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


class TwoTickAction:
    """An action that takes two ticks, like the paper's: it starts on one tick (RUNNING),
    acts on the next (``perform``, which says whether it worked) and then repeats that
    result without acting until its ``reset_rule`` holds when the leaf is ticked anew.

    Ticked while not RUNNING, the action first forgets its last result if ``reset_rule()``
    is true. The memory belongs to the behavior, not to the leaf, so halting the leaf
    keeps it."""

    __slots__ = ("memory", "perform", "reset_rule")

    def __init__(self, reset_rule: Callable[[], bool], perform: Callable[[], bool]) -> None:
        self.reset_rule = reset_rule
        self.perform = perform
        self.memory = Status.INVALID

    def initialise(self) -> None:
        if self.reset_rule():
            self.memory = Status.INVALID

    def update(self) -> Status:
        if self.memory == Status.INVALID:
            self.memory = Status.RUNNING
        elif self.memory == Status.RUNNING:
            self.memory = Status.SUCCESS if self.perform() else Status.FAILURE
        return self.memory


class CheckedAction:
    """An action that looks before it acts. Its effect holds already (``done()``): SUCCESS
    at once, nothing done. It cannot be done (not ``possible()``): ``refuse()`` (unless
    None), then FAILURE at once. Otherwise RUNNING for one tick, then ``perform()``'s
    result; a halt or a new start begins again."""

    __slots__ = ("acting", "done", "perform", "possible", "refuse")

    def __init__(self, done: Callable[[], bool], possible: Callable[[], bool], perform: Callable[[], bool],
                 refuse: Callable[[], object] | None = None) -> None:
        self.done, self.possible, self.perform, self.refuse = done, possible, perform, refuse
        self.acting = False

    def initialise(self) -> None:
        self.acting = False

    def update(self) -> Status:
        if self.acting:
            self.acting = False
            return Status.SUCCESS if self.perform() else Status.FAILURE
        if self.done():
            return Status.SUCCESS
        if not self.possible():
            if self.refuse is not None:
                self.refuse()
            return Status.FAILURE
        self.acting = True
        return Status.RUNNING


class InstantAction:
    """An action done within the tick it is ticked in, such as a glance: ``perform()``'s
    result at once; never RUNNING."""

    __slots__ = ("perform",)

    def __init__(self, perform: Callable[[], bool]) -> None:
        self.perform = perform

    def initialise(self) -> None:
        pass

    def update(self) -> Status:
        return Status.SUCCESS if self.perform() else Status.FAILURE
