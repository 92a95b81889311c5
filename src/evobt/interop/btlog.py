"""BehaviorTree.CPP's own log of a traced episode: the ``.btlog`` file Groot2 replays.

The episode is played again inside BehaviorTree.CPP v4 (through ``behaviortreepy``),
the tree being the XML of :func:`evobt.export.btcpp.to_btcpp_xml`, with BT.CPP's file
logger (``FileLogger2``) attached: every node's status changes, with their times, go to
the file as BT.CPP writes them. The leaves drive the task's own behaviors on a world of
the same episode (stream ``(seed, k)``), as the ``btcpp`` engine does, so BT.CPP plays
the very episode that was traced; its outcome is checked against the trace's. A scenario
that plays several cube layouts plays them one after the other in the same log, the tree
halted between them.

BT.CPP's reactive nodes halt the children they do not return at, so in the log a node
that has just succeeded or failed goes back to IDLE at once, where evobt's engine keeps
its status until the next tick (docs/interop.md: which leaves run, and what they return,
is the same).

The logger writes from a thread of its own, every 10 ms, and drops what that thread has
not yet taken when the logger is destroyed; so the file is closed only once it has
stopped growing, and then read back (:func:`read_btlog`) to check that it holds every
leaf's status change.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import behaviortreepy as bt

from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.evaluate.trace import traceable
from evobt.evaluate.trace_record import EpisodeTrace
from evobt.export.btcpp import NodeIds, to_btcpp_xml
from evobt.genome.tokens import Tree, Vocabulary
from evobt.interop.btlog_format import BtLog, read_btlog
from evobt.rng import RandomStream
from evobt.tasks.base import Task
from evobt.tasks.pickplace.behaviors import make_behavior as pickplace_behavior
from evobt.tasks.pickplace.episode import score_episode
from evobt.tasks.pickplace.task import PickPlaceTask

TO_BTCPP = {
    Status.RUNNING: bt.NodeStatus.RUNNING,
    Status.SUCCESS: bt.NodeStatus.SUCCESS,
    Status.FAILURE: bt.NodeStatus.FAILURE,
}
FROM_BTCPP = {value: key for key, value in TO_BTCPP.items()}
WRITER_PERIOD_S = 0.01
QUIET_PERIODS = 3
WRITER_TIMEOUT_S = 5.0


class _Root:
    """A BT.CPP tree seen as an evobt root node, so evobt's episode loop runs it."""

    def __init__(self, tree: bt.Tree) -> None:
        self.tree = tree
        self.status = Status.INVALID

    def tick(self) -> Status:
        self.status = FROM_BTCPP[self.tree.tick_exactly_once()]
        return self.status

    def halt(self) -> None:
        self.tree.halt_tree()
        self.status = Status.INVALID


class _LoggedPlayer:
    """A BT.CPP tree whose leaves act on the world of the play running, with the file logger on.

    It also writes down, per node uid, each status change a leaf makes (what the log must hold).
    """

    def __init__(self, tree: Tree, vocabulary: Vocabulary, make_behavior: Callable[[str, Any], Behavior]) -> None:
        self.make_behavior = make_behavior
        self.world: Any = None
        self.behaviors: dict[int, Behavior] = {}
        self.changes: dict[int, list[str]] = {}
        factory = bt.BehaviorTreeFactory()
        ids = NodeIds.of(vocabulary)
        for token in vocabulary.conditions:
            factory.register_simple_condition(ids.id_of(token), self._on_start(token))
        for token in vocabulary.actions:
            factory.register_simple_stateful_action(ids.id_of(token), self._on_start(token), self._on_running(token),
                                                    None)
        self.tree = factory.create_tree_from_text(to_btcpp_xml(tree, vocabulary))

    def _behavior(self, node: bt.TreeNode, token: str) -> Behavior:
        uid = node.uid()
        if uid not in self.behaviors:
            self.behaviors[uid] = self.make_behavior(token, self.world)
        return self.behaviors[uid]

    def _record(self, node: bt.TreeNode, status: Status) -> bt.NodeStatus:
        self.changes.setdefault(node.uid(), []).append(status.name)
        return TO_BTCPP[status]

    def _on_start(self, token: str) -> Callable[[bt.TreeNode], bt.NodeStatus]:
        def on_start(node: bt.TreeNode) -> bt.NodeStatus:
            behavior = self._behavior(node, token)
            behavior.initialise()
            return self._record(node, behavior.update())

        return on_start

    def _on_running(self, token: str) -> Callable[[bt.TreeNode], bt.NodeStatus]:
        def on_running(node: bt.TreeNode) -> bt.NodeStatus:
            status = self._behavior(node, token).update()
            return self._record(node, status) if status != Status.RUNNING else TO_BTCPP[status]

        return on_running

    def play(self, world: Any, limits: EpisodeLimits) -> int:
        """One play in ``world`` with fresh behaviors; the tree is halted after it."""
        self.world, self.behaviors = world, {}
        root = _Root(self.tree)
        ticks = run_episode(root, limits)
        root.halt()
        return ticks


def _wait_for_writer(path: Path) -> None:
    """Until the file has not grown for a few of the logger thread's periods."""
    size, quiet = -1, 0
    deadline = time.monotonic() + WRITER_TIMEOUT_S
    while quiet < QUIET_PERIODS and time.monotonic() < deadline:
        time.sleep(WRITER_PERIOD_S)
        now = path.stat().st_size
        quiet = quiet + 1 if now == size else 0
        size = now


def _leaf_changes(log: BtLog) -> dict[int, list[str]]:
    changes: dict[int, list[str]] = {}
    for transition in log.transitions:
        if transition.status != "IDLE":
            changes.setdefault(transition.uid, []).append(transition.status)
    return changes


def write_btlog(trace: EpisodeTrace, task: Task, path: Path) -> None:
    """Play the traced episode in BehaviorTree.CPP with its file logger writing ``path`` (``.btlog``)."""
    if path.suffix != ".btlog":
        raise EvobtError(f"BehaviorTree.CPP's file logger writes only .btlog files, not {path.name}")
    stream = RandomStream.for_episode(trace.seed, trace.episode)
    if isinstance(task, PickPlaceTask):
        player = _LoggedPlayer(trace.tree, task.vocabulary, pickplace_behavior)
    else:
        simulator = traceable(task)
        player = _LoggedPlayer(trace.tree, task.vocabulary, simulator.make_behavior)
    try:
        logger = bt.FileLogger(player.tree, str(path))
    except Exception as exc:
        raise EvobtError(f"cannot write {path}: {exc}") from None
    if isinstance(task, PickPlaceTask):
        level = task.fault_levels[trace.faults]
        outcome = score_episode(trace.tree, task.scenario, level, task.delta, stream,
                                lambda world: player.play(world, EpisodeLimits()))
    else:
        world = simulator.reset(simulator.fault_levels[trace.faults], stream)
        outcome = simulator.outcome(world, trace.tree, player.play(world, simulator.limits))
    _wait_for_writer(path)
    del logger
    if (float(outcome.fitness), bool(outcome.completed)) != (trace.fitness, trace.completed):
        raise EvobtError(f"BehaviorTree.CPP played another episode (fitness {outcome.fitness:g}) than the trace's")
    logged = _leaf_changes(read_btlog(path.read_bytes()))
    if any(logged.get(uid) != changes for uid, changes in player.changes.items()):
        raise EvobtError(f"BehaviorTree.CPP's file logger did not write every status change to {path}")
