"""BehaviorTree.CPP's own log of a traced episode (``.btlog``, what Groot2 replays).

No reader of the format installs from PyPI (Groot2 is a desktop application, and
BehaviorTree.CPP writes the file but has no reader), so the file is read by
:func:`evobt.interop.btlog.read_btlog`, after BehaviorTree.CPP's writer, and checked
against the trace: the tree in it is the traced tree (read back by evobt's importer and
built again by BehaviorTree.CPP itself), and every leaf's and the root's status changes
are those the traced episode implies under BehaviorTree.CPP's reactive nodes.
"""

from __future__ import annotations

from pathlib import Path

import behaviortreepy as bt
import pytest

from evobt.bench.trees import FIG1
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.evaluate.trace import trace_episode
from evobt.evaluate.trace_record import EpisodeTrace
from evobt.export.btcpp import NodeIds
from evobt.export.btcpp_import import from_btcpp_xml
from evobt.genome import read_tree
from evobt.interop.btlog import BtLog, read_btlog, write_btlog
from evobt.tasks import load_task
from evobt.tasks.bricks.task import SOLVED_TREE as BRICKS_TREE
from evobt.tasks.pickplace.task import PickPlaceTask
from support import run_cli


def expected_leaf_changes(trace: EpisodeTrace, position: int) -> list[str]:
    """A leaf's statuses other than IDLE, in order: BT.CPP logs a change, and a leaf that was
    RUNNING on the tick before and is RUNNING again has not changed."""
    changes = []
    for play in trace.plays:
        before = None
        for tick in play.ticks:
            now = dict(tick.leaves).get(position)
            if now is not None and not (now == Status.RUNNING and before == Status.RUNNING):
                changes.append(now.name)
            before = now
    return changes


def expected_root_changes(trace: EpisodeTrace) -> list[str]:
    """The root starts each tick RUNNING, and goes back to IDLE once it has returned SUCCESS or
    FAILURE, or when the play ends (the tree is halted between plays)."""
    changes = []
    for play in trace.plays:
        before = None
        for tick in play.ticks:
            if before != Status.RUNNING:
                changes.append("RUNNING")
            if tick.root != Status.RUNNING:
                changes += [tick.root.name, "IDLE"]
            before = tick.root
        if before == Status.RUNNING:
            changes.append("IDLE")
    return changes


def leaf_uids(log: BtLog, vocabulary) -> list[int]:
    """The uids of the log's leaves, in the tree's token order."""
    return [uid for uid, name in sorted(log.names().items()) if vocabulary.knows(name)]


def check_log(trace: EpisodeTrace, log: BtLog, vocabulary) -> None:
    assert from_btcpp_xml(log.xml.encode("utf-8"), vocabulary) == trace.tree
    uids = leaf_uids(log, vocabulary)
    assert [log.names()[uid] for uid in uids] == list(trace.leaves)
    assert {transition.uid for transition in log.transitions} <= set(log.names())
    times = [transition.microseconds for transition in log.transitions]
    assert times == sorted(times)
    for position, uid in enumerate(uids):
        logged = [t.status for t in log.transitions if t.uid == uid and t.status != "IDLE"]
        assert logged == expected_leaf_changes(trace, position), (position, trace.leaves[position])
    assert [t.status for t in log.transitions if t.uid == 1] == expected_root_changes(trace)


@pytest.mark.parametrize(("scenario", "episode"), [(1, 0), (1, 1), (1, 2), (2, 1), (3, 0)])
def test_the_log_holds_every_status_change_of_the_traced_episode(scenario: int, episode: int,
                                                                 tmp_path: Path) -> None:
    task = PickPlaceTask(scenario)
    trace = trace_episode(read_tree(FIG1, task.vocabulary), task, "stoch3", 4, episode)
    path = tmp_path / "episode.btlog"
    write_btlog(trace, task, path)
    check_log(trace, read_btlog(path.read_bytes()), task.vocabulary)


def test_a_brick_task_is_logged_too(tmp_path: Path) -> None:
    task = load_task("bricks")
    trace = trace_episode(read_tree(BRICKS_TREE, task.vocabulary), task, "hard", 0, 2)
    write_btlog(trace, task, tmp_path / "bricks.btlog")
    check_log(trace, read_btlog((tmp_path / "bricks.btlog").read_bytes()), task.vocabulary)


def test_behaviortree_cpp_builds_the_tree_of_its_log_again(tmp_path: Path) -> None:
    task = PickPlaceTask()
    trace = trace_episode(read_tree(FIG1, task.vocabulary), task, "deterministic", 0, 0)
    write_btlog(trace, task, tmp_path / "fig1.btlog")
    log = read_btlog((tmp_path / "fig1.btlog").read_bytes())
    factory = bt.BehaviorTreeFactory()
    ids = NodeIds.of(task.vocabulary)
    for token in task.vocabulary.conditions:
        factory.register_simple_condition(ids.id_of(token), lambda node: bt.NodeStatus.SUCCESS)
    for token in task.vocabulary.actions:
        factory.register_simple_action(ids.id_of(token), lambda node: bt.NodeStatus.SUCCESS)
    rebuilt = factory.create_tree_from_text(log.xml)
    assert (rebuilt.root_node().uid(), rebuilt.root_node().name()) == (1, log.names()[1])


def test_the_command_writes_the_log(tmp_path: Path) -> None:
    path = tmp_path / "trace.btlog"
    code, err = run_cli("trace", FIG1, "--faults", "stoch3", "--episode", "5", "--output", str(path))
    assert code == 0, err
    task = PickPlaceTask()
    check_log(trace_episode(read_tree(FIG1, task.vocabulary), task, "stoch3", 0, 5), read_btlog(path.read_bytes()),
              task.vocabulary)


def test_a_file_that_is_no_log_and_a_wrong_name_are_refused(tmp_path: Path) -> None:
    with pytest.raises(EvobtError, match="not a BehaviorTree.CPP log"):
        read_btlog(b"<root/>")
    with pytest.raises(EvobtError, match="cut short in its header"):
        read_btlog(b"BTCPP4-FileLogger2\x01\xff\x00\x00\x00<root")
    task = PickPlaceTask()
    trace = trace_episode(read_tree(FIG1, task.vocabulary), task, "deterministic", 0, 0)
    with pytest.raises(EvobtError, match="writes only .btlog files"):
        write_btlog(trace, task, tmp_path / "trace.log")
    code, err = run_cli("trace", FIG1, "--episode", "0", "-o", str(tmp_path / "missing" / "t.btlog"))
    assert code == 2 and err.startswith("error: cannot write") and err.count("\n") == 1


def test_without_behaviortreepy_a_log_is_one_error_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import importlib.util

    real = importlib.util.find_spec

    def find_spec(name: str, *args: object) -> object:
        return None if name == "behaviortreepy" else real(name, *args)

    monkeypatch.setattr(importlib.util, "find_spec", find_spec)
    code, err = run_cli("trace", FIG1, "--episode", "0", "-o", str(tmp_path / "t.btlog"))
    assert (code, err) == (2, "error: a .btlog is written by BehaviorTree.CPP: pip install 'evobt[interop]'\n")
    assert not (tmp_path / "t.btlog").exists()
