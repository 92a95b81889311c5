"""What a traced episode is, and how its leaves are watched.

A :class:`LeafWatcher` wraps each leaf's behavior as the tree is built and records what
it returns; nothing in the engine changes. Every tick starts at the tree's first leaf
(reactive nodes tick from their first child), so the watcher knows where ticks begin,
and the root's status follows from the statuses of the leaves that ran
(:func:`root_status`); :func:`ending_of` says which of the episode loop's rules stopped it.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from evobt.engine.episode import EpisodeLimits
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.genome.spans import fold_tree
from evobt.genome.tokens import SEQUENCE, Tree

Snapshot = Callable[[], dict[str, str]]
"""What the world looks like now, as named values to show."""

@dataclass(frozen=True)
class Change:
    """One named value of the world that a tick changed."""

    name: str
    before: str
    after: str


@dataclass(frozen=True)
class Tick:
    """One tick: the leaves that ran, in order, as (leaf position, status), and what it changed."""

    number: int
    leaves: tuple[tuple[int, Status], ...]
    root: Status
    changes: tuple[Change, ...] = ()
    events: tuple[str, ...] = ()
    """What the simulator reported during the tick (MuJoCo: each action's result)."""
    clock: float | None = None
    """The task's time after the tick, in seconds, where the task keeps one."""


@dataclass(frozen=True)
class Ending:
    """Why the episode loop stopped: ``successes``, ``failures`` or ``ticks``, at tick ``tick``."""

    reason: str
    tick: int
    limits: EpisodeLimits

    def describe(self) -> str:
        if self.reason == "successes":
            return f"the root succeeded {self.limits.successes_in_a_row} ticks in a row"
        if self.reason == "failures":
            return f"the root failed for the {_ordinal(self.limits.max_failures)} time"
        return f"the {self.limits.max_ticks} ticks ran out"


@dataclass(frozen=True)
class Play:
    """The tree run once in one fresh world (scenario 2 plays three cube layouts per episode)."""

    title: str
    start: dict[str, str]
    ticks: tuple[Tick, ...]
    ending: Ending
    goal: bool
    """Whether the task's goal holds in the world the play ended in."""
    fitness: float | None = None


@dataclass(frozen=True)
class EpisodeTrace:
    """One episode of one tree, and its outcome exactly as scoring gives it."""

    tree: Tree
    setting: str
    """Task and its settings, in words (``pickplace scenario 1, faults stoch3, delta 0``)."""
    faults: str
    seed: int
    episode: int
    plays: tuple[Play, ...]
    completed: bool
    fitness: float | None
    world_note: str
    """What the changes shown are."""
    warnings: tuple[str, ...] = ()

    @property
    def leaves(self) -> tuple[str, ...]:
        return leaf_tokens(self.tree)


def _ordinal(n: int) -> str:
    suffix = "th" if 10 <= n % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(n % 10, "th")
    return f"{n}{suffix}"


def leaf_tokens(tree: Sequence[str]) -> tuple[str, ...]:
    """The leaves of a tree in token order: position ``i`` in a trace is ``leaf_tokens(tree)[i]``."""
    return tuple(fold_tree(tree, lambda token: [token], lambda _kind, children: [t for c in children for t in c]))


def root_status(tree: Sequence[str], ran: Mapping[int, Status]) -> Status:
    """The root's status on a tick in which the leaves ``ran`` (position -> status) ran.

    A reactive node returns at its first child that is RUNNING or decides it (FAILURE for
    a Sequence, SUCCESS for a Fallback), and otherwise the other result.
    """
    counter = iter(range(len(tree)))

    def leaf(_token: str) -> Callable[[], Status | None]:
        position = next(counter)
        return lambda: ran.get(position)

    def control(kind: str, children: list[Callable[[], Status | None]]) -> Callable[[], Status | None]:
        decisive = Status.FAILURE if kind == SEQUENCE else Status.SUCCESS
        exhausted = Status.SUCCESS if kind == SEQUENCE else Status.FAILURE

        def status() -> Status | None:
            for child in children:
                result = child()
                if result is None:
                    return None
                if result in (Status.RUNNING, decisive):
                    return result
            return exhausted

        return status

    status = fold_tree(tree, leaf, control)()
    if status is None:
        raise AssertionError("the leaves that ran do not decide the root")
    return status


def ending_of(roots: Sequence[Status], limits: EpisodeLimits) -> Ending:
    """Which of the episode loop's rules stopped it, given the root's status on each tick."""
    successes = failures = 0
    for tick, status in enumerate(roots, start=1):
        if status == Status.SUCCESS:
            successes += 1
            if successes >= limits.successes_in_a_row:
                return Ending("successes", tick, limits)
        else:
            successes = 0
            if status == Status.FAILURE:
                failures += 1
                if failures >= limits.max_failures:
                    return Ending("failures", tick, limits)
    return Ending("ticks", len(roots), limits)


class _WatchedLeaf:
    """A leaf's behavior that tells the watcher what it returns; the first leaf also tells
    it that a tick starts (before its ``initialise``, or its ``update`` while RUNNING)."""

    __slots__ = ("behavior", "opened", "position", "watcher")

    def __init__(self, behavior: Behavior, position: int, watcher: LeafWatcher) -> None:
        self.behavior, self.position, self.watcher = behavior, position, watcher
        self.opened = False

    def initialise(self) -> None:
        if self.position == 0:
            self.watcher.tick_starts()
            self.opened = True
        self.behavior.initialise()

    def update(self) -> Status:
        if self.position == 0 and not self.opened:
            self.watcher.tick_starts()
        self.opened = False
        status = self.behavior.update()
        self.watcher.ran(self.position, status)
        return status


class LeafWatcher:
    """Records one play of a tree: wrap each new leaf behavior with :meth:`watch`, in token order.

    ``snapshot`` (optional) describes the world: it is read at :meth:`begin`, before the
    first tick, and after every tick. ``clock`` (optional) reads the task's time.
    Simulator events may be added with :meth:`event` while a tick runs.
    """

    def __init__(self, tree: Tree, snapshot: Snapshot | None = None, clock: Callable[[], float] | None = None) -> None:
        self.tree, self.snapshot, self.clock = tree, snapshot, clock
        self.ticks: list[Tick] = []
        self.start: dict[str, str] = {}
        self._built = 0
        self._open = False
        self._before: dict[str, str] = {}
        self._ran: dict[int, Status] = {}
        self._order: list[tuple[int, Status]] = []
        self._events: list[str] = []

    def watch(self, behavior: Behavior) -> Behavior:
        self._built += 1
        return _WatchedLeaf(behavior, self._built - 1, self)

    def begin(self) -> None:
        """The world is ready and no tick has run: remember how it starts."""
        self.start = self._before = self._read()

    def tick_starts(self) -> None:
        self._close()
        self._open = True

    def ran(self, position: int, status: Status) -> None:
        self._ran[position] = status
        self._order.append((position, status))

    def event(self, text: str) -> None:
        self._events.append(text)

    def finish(self, ticks: int) -> tuple[Tick, ...]:
        """Close the last tick; the play's ticks (``ticks``: how many the episode loop ran)."""
        self._close()
        if len(self.ticks) != ticks:
            raise AssertionError(f"the watcher saw {len(self.ticks)} ticks, the episode loop ran {ticks}")
        return tuple(self.ticks)

    def _read(self) -> dict[str, str]:
        return self.snapshot() if self.snapshot is not None else {}

    def _close(self) -> None:
        if not self._open:
            return
        after = self._read()
        changes = tuple(
            Change(name, self._before.get(name, "-"), value)
            for name, value in after.items()
            if self._before.get(name) != value
        )
        clock = self.clock() if self.clock is not None else None
        root = root_status(self.tree, self._ran)
        self.ticks.append(Tick(len(self.ticks) + 1, tuple(self._order), root, changes, tuple(self._events), clock))
        self._before = after
        self._ran, self._order, self._events = {}, [], []
        self._open = False


# ----- a trace as plain data (robosuite's child process sends its traces so) -----


def trace_to_data(trace: EpisodeTrace) -> dict[str, Any]:
    """The trace as JSON-ready values; :func:`trace_from_data` reads them back unchanged."""
    return asdict(trace)


def _tick_from_data(data: Mapping[str, Any]) -> Tick:
    return Tick(int(data["number"]), tuple((int(position), Status(status)) for position, status in data["leaves"]),
                Status(data["root"]), tuple(Change(**change) for change in data["changes"]),
                tuple(data["events"]), data["clock"])


def _play_from_data(data: Mapping[str, Any]) -> Play:
    ending = data["ending"]
    return Play(data["title"], dict(data["start"]), tuple(_tick_from_data(tick) for tick in data["ticks"]),
                Ending(ending["reason"], int(ending["tick"]), EpisodeLimits(**ending["limits"])),
                bool(data["goal"]), data["fitness"])


def trace_from_data(data: Mapping[str, Any]) -> EpisodeTrace:
    return EpisodeTrace(tuple(data["tree"]), data["setting"], data["faults"], int(data["seed"]), int(data["episode"]),
                        tuple(_play_from_data(play) for play in data["plays"]), bool(data["completed"]),
                        data["fitness"], data["world_note"], tuple(data["warnings"]))
