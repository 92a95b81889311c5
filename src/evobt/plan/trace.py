"""Running a planned tree once in the task's own simulator, and watching it.

The planner needs more than a fitness: which leaf made the root fail on the last tick,
what the conditions say in the world the episode ends in, and what the facts (what no
condition checks) have become. Facts follow the declared effects of the actions the
episode actually performed: an action that acts (the tick after it said RUNNING) and
succeeds applies the first of its rules whose needs held just before.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior, Node
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.genome.tokens import FALLBACK
from evobt.plan.shape import Node as PlanNode
from evobt.plan.shape import Step, leaves, to_tokens
from evobt.rng import RandomStream
from evobt.tasks.planning import ActionRule, PlanningModel

PLANNING_STREAM = RandomStream.for_episode(0, 0).state
"""The tidy plan's episodes start from this stream: it plans one episode."""


@dataclass
class Trace:
    """What one episode of the tree did."""

    root_status: Status
    ticks: int
    last_statuses: dict[int, Status]
    """Keyed by ``id`` of each :class:`Step` that was ticked on the last tick."""
    state: frozenset[str]
    """The conditions that hold in the final world and the facts believed true."""
    goal_holds: bool
    seen: dict[int, tuple[frozenset[str], frozenset[str]]] = field(default_factory=dict)
    """When recorded: keyed by ``id`` of each :class:`Step` that was ticked, what held just
    before its first tick and just before its last."""

    def status(self, node: PlanNode) -> Status | None:
        """The status ``node`` returned on the last tick (None: not ticked then)."""
        if isinstance(node, Step):
            return self.last_statuses.get(id(node))
        for child in node.children:
            status = self.status(child)
            if status is None:
                return None
            stop = Status.SUCCESS if node.kind == FALLBACK else Status.FAILURE
            if status in (stop, Status.RUNNING):
                return status
        return Status.FAILURE if node.kind == FALLBACK else Status.SUCCESS

    def culprit(self, node: PlanNode) -> Step | None:
        """The leaf whose FAILURE made ``node`` fail on the last tick."""
        if isinstance(node, Step):
            return node if self.status(node) == Status.FAILURE else None
        if node.kind == FALLBACK:
            return self.culprit(node.children[-1])
        for child in node.children:
            if self.status(child) == Status.FAILURE:
                return self.culprit(child)
        return None


@dataclass
class _Watch:
    """Shared by the watched leaves of one episode."""

    model: PlanningModel
    probes: dict[str, Behavior]
    facts: set[str] = field(default_factory=set)
    tick: int = 0
    statuses: dict[int, tuple[int, Status]] = field(default_factory=dict)
    before: frozenset[str] = frozenset()
    """What held just before the action now acting."""
    recording: bool = False
    seen: dict[int, tuple[frozenset[str], frozenset[str]]] = field(default_factory=dict)
    snapshot: frozenset[str] | None = None
    """What holds now, while no action has been ticked since it was asked."""

    def holds(self) -> frozenset[str]:
        true = {name for name, probe in self.probes.items() if _ask(probe)}
        return frozenset(true | self.facts)

    def record(self, step: Step) -> None:
        """Remember what holds as ``step`` is ticked (first and last time)."""
        if self.snapshot is None:
            self.snapshot = self.holds()
        first = self.seen.get(id(step), (self.snapshot,))[0]
        self.seen[id(step)] = (first, self.snapshot)

    def performed(self, step: Step) -> None:
        """Apply the effects on facts of the rule the action just succeeded by."""
        rule = _rule_in_force(self.model, step, self.before)
        if rule is not None:
            self.facts.difference_update(name for name in rule.makes_false if name in self.model.facts)
            self.facts.update(name for name in rule.makes_true if name in self.model.facts)

    def about_to_act(self) -> None:
        self.before = self.holds()


def _ask(probe: Behavior) -> bool:
    probe.initialise()
    return probe.update() == Status.SUCCESS


def _rule_in_force(model: PlanningModel, step: Step, before: frozenset[str]) -> ActionRule | None:
    candidates = ([step.rule] if step.rule is not None else []) + [
        rule for rule in model.rules if rule.action == step.token and rule is not step.rule]
    for rule in candidates:
        if set(rule.needs) <= before:
            return rule
    return None


class _WatchedLeaf:
    """A leaf's behavior, recording what it returns and, for actions, what it did."""

    __slots__ = ("behavior", "is_action", "previous", "step", "watch")

    def __init__(self, step: Step, behavior: Behavior, watch: _Watch, is_action: bool) -> None:
        self.step, self.behavior, self.watch, self.is_action = step, behavior, watch, is_action
        self.previous = Status.INVALID

    def initialise(self) -> None:
        self.behavior.initialise()

    def update(self) -> Status:
        if self.watch.recording:
            self.watch.record(self.step)
        acting = self.is_action and self.previous == Status.RUNNING
        if acting:
            self.watch.about_to_act()
        status = self.behavior.update()
        if self.is_action:
            self.watch.snapshot = None
        if acting and status == Status.SUCCESS:
            self.watch.performed(self.step)
        self.previous = status
        self.watch.statuses[id(self.step)] = (self.watch.tick, status)
        return status


class _CountedRoot:
    """The root, counting ticks so that the last tick's statuses can be told apart."""

    def __init__(self, root: Node, watch: _Watch) -> None:
        self.root, self.watch = root, watch
        self.last = Status.INVALID

    def tick(self) -> Status:
        self.watch.tick += 1
        self.last = self.root.tick()
        return self.last

    def halt(self) -> None:
        self.root.halt()


def simulate(task: Any, level: str, model: PlanningModel, tree: PlanNode, goal: tuple[str, ...],
             stream: int = PLANNING_STREAM, record: bool = False) -> Trace:
    """One episode of ``tree`` at ``level``, from the stream of state ``stream`` (the
    planner's fixed one by default); ``record``: keep what held as each leaf was ticked."""
    try:
        world = task.reset(task.fault_levels[level], RandomStream(stream))
        named = sorted(name for name in model.names() | set(goal) if task.vocabulary.is_condition(name))
        watch = _Watch(model, {name: task.make_behavior(name, world) for name in named}, recording=record)
        steps = iter(leaves(tree))

        def watched(token: str) -> Behavior:
            step = next(steps)
            assert step.token == token, "leaves are built in token order"
            return _WatchedLeaf(step, task.make_behavior(token, world), watch, task.vocabulary.is_action(token))

        root = _CountedRoot(build_tree(to_tokens(tree), watched), watch)
        ticks = run_episode(root, getattr(task, "limits", EpisodeLimits()))
    except EvobtError:
        raise
    except Exception as exc:
        raise EvobtError(f"the task's simulator failed while planning: {type(exc).__name__}: {exc}") from None
    last = {key: status for key, (tick, status) in watch.statuses.items() if tick == watch.tick}
    state = watch.holds()
    return Trace(root.last, ticks, last, state, all(name in state for name in goal), watch.seen)
