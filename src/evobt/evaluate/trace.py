"""One episode of a tree, tick by tick: which leaves ran, what each returned, what changed
in the world, and why the episode ended.

Episode ``k`` is episode ``k`` of the scoring: it draws from the stream of ``(seed, k)``
and runs the same code (the paper's task through its reference engine in
``tasks/pickplace``, a :class:`~evobt.tasks.base.SimulatorTask` through the readable
engine in ``engine/``), so its outcome is the scored one. Nothing in the engine changes:
each leaf's behavior is wrapped by a :class:`LeafWatcher`, which records what it returns.
Every tick starts at the tree's first leaf (reactive nodes tick from their first child),
so the watcher knows where ticks begin, and the root's status follows from the statuses
of the leaves that ran (:func:`root_status`).

What changed in the world: the paper's task shows its world state (robot pose, head,
arm, cubes, flags); another task shows the conditions of its vocabulary that changed
value, each condition asked after every tick (the stream's state is put back after
asking, so asking draws nothing).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.genome.spans import fold_tree
from evobt.genome.tokens import SEQUENCE, Tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import SimulatorTask, Task
from evobt.tasks.pickplace import world as geometry
from evobt.tasks.pickplace.behaviors import make_behavior
from evobt.tasks.pickplace.episode import cube_layouts, score_episode
from evobt.tasks.pickplace.fitness import episode_cost
from evobt.tasks.pickplace.simulator import HEAD_UP, NO_CUBE, PickPlaceWorld
from evobt.tasks.pickplace.task import PickPlaceTask

Snapshot = Callable[[], dict[str, str]]
"""What the world looks like now, as named values to show."""

ARM_NAMES = ("stretched", "tucked", "up", "down", "pick", "place")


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


# ----- the paper's task, through its reference engine -----


def _yes(value: bool) -> str:
    return "yes" if value else "no"


def _cube(w: PickPlaceWorld, cube: int) -> str:
    if w.held == cube:
        return "held"
    if w.cube_at_goal(cube):
        return "at goal"
    x, y, z = w.cubes[cube]
    return f"({x:.2f}, {y:.2f}, {z:.2f})"


def pickplace_state(w: PickPlaceWorld) -> dict[str, str]:
    """The state-machine world as a person reads it (the task's time is the tick's clock)."""
    state = {
        "pose": geometry.POSE_NAMES[w.pose] if w.pose >= 0 else f"between poses at ({w.x:.2f}, {w.y:.2f})",
        "localised": _yes(w.localised),
        "head": "up" if w.head == HEAD_UP else "down",
        "arm": ARM_NAMES[w.arm],
        "holding": f"cube{w.held}" if w.held != NO_CUBE else "nothing",
    }
    state.update({f"cube{cube}": _cube(w, cube) for cube in range(len(w.cubes))})
    visited = [str(table) for table, seen in enumerate(w.visited) if seen]
    state["tables visited"] = ", ".join(visited) or "none"
    state["manipulating"] = _yes(w.manipulating)
    state["moving"] = _yes(w.moving)
    return state


def layout_title(scenario: int, index: int) -> str:
    """Names a play of a multi-layout scenario (scenario 2: the cube at one of three tables)."""
    layouts = cube_layouts(scenario)
    if len(layouts) == 1:
        return ""
    tables = " and ".join(f"pick table {spawn}" for spawn in layouts[index])
    return f"layout {index + 1} of {len(layouts)}: the cube on {tables}"


def trace_pickplace(tree: Tree, task: PickPlaceTask, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` in the paper's task, through its reference engine."""
    level = task.fault_levels[faults]
    plays: list[Play] = []
    length = tree_length(tree)

    def run(w: PickPlaceWorld) -> int:
        watcher = LeafWatcher(tree, lambda: pickplace_state(w), lambda: w.time)
        watcher.begin()
        limits = EpisodeLimits()
        ticks = run_episode(build_tree(tree, lambda token: watcher.watch(make_behavior(token, w))), limits)
        played = watcher.finish(ticks)
        plays.append(Play(
            layout_title(task.scenario, len(plays)), watcher.start, played,
            ending_of([tick.root for tick in played], limits), w.task_done(), -episode_cost(w, length, task.delta),
        ))
        return ticks

    outcome = score_episode(tree, task.scenario, level, task.delta, RandomStream.for_episode(seed, episode), run)
    setting = f"pickplace scenario {task.scenario}, faults {faults}, delta {task.delta:g}"
    note = "world state after each tick (task time in seconds)"
    return EpisodeTrace(tree, setting, faults, seed, episode, tuple(plays), outcome.completed, outcome.fitness, note)


# ----- any simulator task, through the readable engine -----


def traceable(task: Task) -> SimulatorTask:
    """``task`` if its episodes are the readable engine's (a SimulatorTask that keeps its
    ``score_episode``), so a trace plays the very episode scoring plays."""
    if not isinstance(task, SimulatorTask):
        raise EvobtError(
            f"task {task.name!r} scores its own episodes (it is no SimulatorTask), so its leaves cannot be watched"
        )
    if type(task).score_episode is not SimulatorTask.score_episode:
        raise EvobtError(
            f"task {task.name!r} overrides score_episode, so a traced episode might not be the scored one"
        )
    return task


def _conditions_snapshot(task: SimulatorTask, world: Any, stream: RandomStream) -> Snapshot:
    probes = {name: task.make_behavior(name, world) for name in task.vocabulary.conditions}

    def snapshot() -> dict[str, str]:
        state = stream.state
        values = {}
        for name, probe in probes.items():
            probe.initialise()
            values[name] = "true" if probe.update() == Status.SUCCESS else "false"
        stream.state = state
        return values

    return snapshot


def trace_task(task: Task, tree: Tree, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` of a simulator task at fault level ``faults``."""
    simulator = traceable(task)
    stream = RandomStream.for_episode(seed, episode)
    world = simulator.reset(simulator.fault_levels[faults], stream)
    watcher = LeafWatcher(tree, _conditions_snapshot(simulator, world, stream))
    watcher.begin()
    ticks = run_episode(build_tree(tree, lambda token: watcher.watch(simulator.make_behavior(token, world))),
                        simulator.limits)
    played = watcher.finish(ticks)
    outcome = simulator.outcome(world, tree, ticks)
    play = Play("", watcher.start, played, ending_of([tick.root for tick in played], simulator.limits),
                bool(outcome.completed), float(outcome.fitness))
    scored = simulator.score_episode(tree, faults, RandomStream.for_episode(seed, episode))
    warnings = ()
    if (float(scored.fitness), bool(scored.completed)) != (float(outcome.fitness), bool(outcome.completed)):
        warnings = (
            f"asking the conditions changed this episode: scored, it gives fitness {float(scored.fitness):g} "
            f"(completed: {_yes(bool(scored.completed))}); the task's conditions change its world",
        )
    note = "the conditions of the task's vocabulary that changed value (each asked after every tick)"
    return EpisodeTrace(tree, f"{task.name}, faults {faults}", faults, seed, episode, (play,), bool(outcome.completed),
                        float(outcome.fitness), note, warnings)


def trace_episode(tree: Tree, task: Task, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed``, exactly as ``evobt evaluate`` scores it, tick by tick."""
    if faults not in task.fault_levels:
        known = ", ".join(task.fault_levels)
        raise EvobtError(f"unknown fault level {faults!r} of task {task.name}; known levels: {known}")
    if isinstance(task, PickPlaceTask):
        return trace_pickplace(tree, task, faults, seed, episode)
    return trace_task(task, tree, faults, seed, episode)
