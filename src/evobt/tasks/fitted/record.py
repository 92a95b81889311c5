"""What a detailed episode tells a fitted model: each action's run, read as abstract states.

A detailed task that can be fitted plays an episode with every action leaf wrapped in a
:class:`RecordingLeaf`. The wrapper watches the action's memory (the state machine's
two-tick memory, which MuJoCo's and robosuite's leaves keep too):

- a **step** is a stretch of the action's run, from its first acting tick to its result
  or to the first tick that changed the abstract state, whichever comes first: the state
  before and after, the result (RUNNING where the action goes on), the ticks it acted and
  the task time spent. A run that changes the world as it goes (a place that sets the
  cube on the goal before it lets go, a move that loses the robot's localisation half
  way) is so a chain of steps; one stopped before its result (the tree turned elsewhere,
  the episode ended) leaves its changes in the steps it made;
- a **launch** is the action's start tick: the change it made to the state then (the
  paper's arm and move actions raise a flag, ``manipulating`` or ``moving``, that other
  actions' restart rules read), usually none;
- a **restart** is what happened when the action was ticked anew while it held a result:
  whether its memory was emptied (it runs again) or kept, in which abstract state.

An abstract state is a tuple of small integers, one per feature the task names (its
conditions' values first, then what its actions' restart rules read, such as the pose
the robot stands at). :class:`Observation` adds the state's cost (the fitness terms read
from the world, without the tree's size and the time) and whether the task is complete.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from evobt.engine.nodes import Behavior
from evobt.engine.status import Status

State = tuple[int, ...]
Change = tuple[tuple[int, int], ...]
"""(feature, new value) for each feature that changed."""


def change_between(before: State, after: State) -> Change:
    return tuple((i, v) for i, (b, v) in enumerate(zip(before, after, strict=True)) if b != v)


def with_change(state: State, change: Change) -> State:
    """``state`` with each (feature, value) of ``change`` set: the inverse of :func:`change_between`."""
    values = list(state)
    for feature, value in change:
        values[feature] = value
    return tuple(values)


@dataclass(frozen=True)
class Observation:
    state: State
    cost: float
    completed: bool
    time: float


@dataclass(frozen=True)
class Step:
    before: State
    action: str
    result: Status
    """SUCCESS or FAILURE where the run ended; RUNNING where it changed the state and went on."""
    after: State
    ticks: int
    time: float


@dataclass
class PartLog:
    """One world of an episode (scenario 2 plays three in turn): where it started, each
    step, restart and launch, and each state seen as a step began or ended, with its cost."""

    start: Observation
    steps: list[Step] = field(default_factory=list)
    restarts: Counter[tuple[State, str, bool]] = field(default_factory=Counter)
    launches: Counter[tuple[str, Change]] = field(default_factory=Counter)
    seen: list[Observation] = field(default_factory=list)
    end: Observation | None = None


@dataclass
class EpisodeLog:
    """A detailed episode as a fitted model reads it, with the detailed outcome it had."""

    parts: list[PartLog]
    fitness: float
    completed: bool

    def as_data(self) -> dict[str, Any]:
        return {
            "fitness": self.fitness,
            "completed": self.completed,
            "parts": [_part_data(part) for part in self.parts],
        }

    @classmethod
    def from_data(cls, data: dict[str, Any]) -> EpisodeLog:
        return cls([_part_from(part) for part in data["parts"]], float(data["fitness"]), bool(data["completed"]))


def _observation_data(o: Observation) -> list[Any]:
    return [list(o.state), o.cost, o.completed, o.time]


def _observation_from(data: list[Any]) -> Observation:
    return Observation(tuple(int(v) for v in data[0]), float(data[1]), bool(data[2]), float(data[3]))


def _part_data(part: PartLog) -> dict[str, Any]:
    assert part.end is not None
    return {
        "start": _observation_data(part.start),
        "end": _observation_data(part.end),
        "steps": [[list(s.before), s.action, int(s.result), list(s.after), s.ticks, s.time] for s in part.steps],
        "restarts": [[list(state), action, reset, count] for (state, action, reset), count in part.restarts.items()],
        "seen": [_observation_data(o) for o in part.seen],
        "launches": [[action, [list(c) for c in change], count] for (action, change), count in part.launches.items()],
    }


def _part_from(data: dict[str, Any]) -> PartLog:
    steps = [Step(tuple(b), str(a), Status(r), tuple(af), int(k), float(t)) for b, a, r, af, k, t in data["steps"]]
    restarts: Counter[tuple[State, str, bool]] = Counter()
    for state, action, reset, count in data["restarts"]:
        restarts[(tuple(state), str(action), bool(reset))] += int(count)
    launches: Counter[tuple[str, Change]] = Counter()
    for action, change, count in data["launches"]:
        launches[(str(action), tuple((int(f), int(v)) for f, v in change))] += int(count)
    part = PartLog(_observation_from(data["start"]), steps, restarts, launches,
                   [_observation_from(o) for o in data["seen"]])
    part.end = _observation_from(data["end"])
    return part


Observe = Callable[[], Observation]
"""Reads the abstract state, cost and completion of the world being played."""


class RecordingLeaf:
    """An action's behavior, unchanged, with its steps and restarts written to ``part``."""

    __slots__ = ("_acting", "behavior", "observe", "part", "token")

    def __init__(self, token: str, behavior: Behavior, observe: Observe, part: PartLog) -> None:
        self.token = token
        self.behavior = behavior
        self.observe = observe
        self.part = part
        self._acting: tuple[State, float, int, float] | None = None
        """While the action acts: the state it started from, its time then, ticks and time so far."""

    def initialise(self) -> None:
        held = self.behavior.memory  # type: ignore[attr-defined]
        self.behavior.initialise()
        if held is not None and held != Status.RUNNING:
            emptied = self.behavior.memory is None  # type: ignore[attr-defined]
            self.part.restarts[(self.observe().state, self.token, emptied)] += 1

    def update(self) -> Status:
        memory = self.behavior.memory  # type: ignore[attr-defined]
        if memory is None:
            before = self.observe().state
            status = self.behavior.update()
            self.part.launches[(self.token, change_between(before, self.observe().state))] += 1
            return status
        if memory != Status.RUNNING:
            return self.behavior.update()
        before = self.observe()
        if self._acting is None:
            self._acting = (before.state, before.time, 0, 0.0)
            self.part.seen.append(before)
        status = self.behavior.update()
        after = self.observe()
        start, _, ticks, spent = self._acting
        ticks, spent = ticks + 1, spent + (after.time - before.time)
        if status == Status.RUNNING and after.state == start:
            self._acting = (start, before.time, ticks, spent)
        else:
            self._acting = None if status != Status.RUNNING else (after.state, after.time, 0, 0.0)
            self.part.steps.append(Step(start, self.token, status, after.state, ticks, spent))
            self.part.seen.append(after)
        return status


def recording(token: str, behavior: Behavior, observe: Observe, part: PartLog) -> Behavior:
    """The leaf's behavior as the episode should tick it: actions recorded, conditions as they are."""
    if token.endswith("?"):
        return behavior
    return RecordingLeaf(token, behavior, observe, part)
