"""The py_trees 2.x engines: stock non-memory composites and the reference-rule subclasses."""

from __future__ import annotations

import json
from pathlib import Path

import py_trees
import pytest
from py_trees.common import Status as PtStatus

from evobt import evaluate
from evobt.engine.build import build_tree
from evobt.engine.nodes import ControlNode
from evobt.evaluate.evaluators import get_evaluator
from evobt.interop.agreement import REFERENCE_SOLUTIONS, measure, random_trees
from evobt.interop.pytrees_engine import (
    FROM_PYTREES,
    ReferenceSelector,
    ReferenceSequence,
    SimulatorBehaviour,
    build_pytrees,
    leaf_factory,
    to_pytrees,
)
from evobt.rng import RandomStream
from evobt.tasks.pickplace.behaviors import make_behavior
from evobt.tasks.pickplace.faults import fault_level
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.simulator import PickPlaceWorld

VALUES = json.loads((Path(__file__).parent / "data" / "reference-values.json").read_text(encoding="utf-8"))
FIG1 = tuple(REFERENCE_SOLUTIONS[0][0].split())


def world(seed: int = 0, faults: str = "stoch3") -> PickPlaceWorld:
    return PickPlaceWorld([0], fault_level(faults), RandomStream.for_episode(seed, 0))


def test_to_pytrees_builds_non_memory_composites_over_simulator_leaves() -> None:
    root = to_pytrees(FIG1, world())
    assert type(root) is py_trees.composites.Selector and root.memory is False
    sequence = root.children[1]
    assert type(sequence) is py_trees.composites.Sequence and sequence.memory is False
    assert [child.name for child in sequence.children] == ["localise", "up", "Fallback", "down", "pick",
                                                           "move_place", "place"]  # fmt: skip
    assert all(isinstance(child, SimulatorBehaviour) for child in root.children[1].children if not child.children)
    exact = to_pytrees(FIG1, world(), exact=True)
    assert isinstance(exact, ReferenceSelector) and isinstance(exact.children[1], ReferenceSequence)


def test_the_fig1_root_ticks_to_completion_in_py_trees() -> None:
    w = world(faults="deterministic")
    root = to_pytrees(FIG1, w)
    statuses = []
    for _ in range(60):
        root.tick_once()
        statuses.append(root.status)
        if statuses[-2:] == [PtStatus.SUCCESS, PtStatus.SUCCESS]:
            break
    assert w.task_done()
    assert statuses[-2:] == [PtStatus.SUCCESS, PtStatus.SUCCESS]


@pytest.mark.parametrize("engine", ["pytrees", "pytrees-exact"])
@pytest.mark.parametrize(("tree", "scenario"), REFERENCE_SOLUTIONS, ids=["fig1", "safe", "scenario2", "scenario3"])
def test_the_reference_solutions_score_as_in_the_reference(engine: str, tree: str, scenario: int) -> None:
    ours = evaluate(tree, scenario=scenario, faults="stoch3", episodes=30, engine=engine)
    reference = evaluate(tree, scenario=scenario, faults="stoch3", episodes=30, engine="reference")
    assert ours.fitness == reference.fitness and ours.completed == reference.completed
    deterministic = evaluate(tree, scenario=scenario, episodes=20, engine=engine)
    assert deterministic.completed_fraction == 1.0
    assert deterministic.fitness_mean == pytest.approx(evaluate(tree, scenario=scenario).fitness_mean, rel=0.01)


@pytest.mark.parametrize("engine", ["pytrees", "pytrees-exact"])
def test_the_trees_of_the_authors_values_score_identically(engine: str) -> None:
    reference, other = get_evaluator("reference"), get_evaluator(engine)
    for key, faults, delta in [("deterministic", "deterministic", 0.0), ("stoch4", "stoch4", 0.0),
                               ("safety_delta150", "safety", 150.0)]:  # fmt: skip
        settings = PickPlaceSettings.of(1, faults, delta)
        for entry in VALUES[key]:
            tree = tuple(entry["tree"].split())
            assert other.score(tree, settings, 5, range(20)) == reference.score(tree, settings, 5, range(20))


@pytest.mark.parametrize(("engine", "count"), [("pytrees", 1000), ("pytrees-exact", 300)])
def test_py_trees_agrees_exactly_with_the_reference_on_random_trees(engine: str, count: int) -> None:
    result = measure(random_trees(count, seed=4), engine, PickPlaceSettings.of(1, "stoch3"), seed=1, episodes=5)
    assert result.identical == count, result.differing[:3]


def _evobt_prefix(root) -> list:
    nodes, pending = [], [root]
    while pending:
        node = pending.pop()
        nodes.append(node)
        if isinstance(node, ControlNode):
            pending.extend(reversed(node.children))
    return nodes


def _pytrees_prefix(root) -> list:
    nodes, pending = [], [root]
    while pending:
        node = pending.pop()
        nodes.append(node)
        pending.extend(reversed(node.children))
    return nodes


def _statuses_tick_by_tick(tree: tuple[str, ...], exact: bool, seed: int) -> tuple[list, list]:
    """Status of every node after every tick, in the reference engine and in py_trees."""
    w1, w2 = world(seed), world(seed)
    reference = build_tree(tree, lambda token: make_behavior(token, w1))
    other = build_pytrees(tree, leaf_factory(w2), exact)
    ours_nodes, their_nodes = _evobt_prefix(reference), _pytrees_prefix(other)
    ours, theirs = [], []
    for _ in range(30):
        reference.tick()
        other.tick_once()
        ours.append([node.status for node in ours_nodes])
        theirs.append([FROM_PYTREES[node.status] for node in their_nodes])
    return ours, theirs


def test_the_exact_composites_keep_every_node_status_of_the_reference() -> None:
    for index, tree in enumerate(random_trees(200, seed=9)):
        ours, theirs = _statuses_tick_by_tick(tree, exact=True, seed=index)
        assert ours == theirs, " ".join(tree)


def test_the_stock_composites_differ_in_bookkeeping_but_run_the_same_leaves() -> None:
    """Stock py_trees leaves other statuses on nodes that are not running; the RUNNING
    leaves, the only statuses a leaf's behaviour depends on, are the same every tick."""
    differing = 0
    for index, tree in enumerate(random_trees(300, seed=10)):
        ours, theirs = _statuses_tick_by_tick(tree, exact=False, seed=index)
        differing += ours != theirs
        running = [[k for k, s in enumerate(tick) if s == s.RUNNING] for tick in ours]
        assert running == [[k for k, s in enumerate(tick) if s == s.RUNNING] for tick in theirs], " ".join(tree)
    assert differing > 0


class Scripted(py_trees.behaviour.Behaviour):
    """A leaf returning the given statuses in turn."""

    def __init__(self, name: str, script: list[PtStatus]) -> None:
        super().__init__(name)
        self.script = list(script)

    def update(self) -> PtStatus:
        return self.script.pop(0)


def test_a_selector_that_succeeded_halts_the_old_child_only_under_the_reference_rule() -> None:
    """Tick 1: A fails, B succeeds. Tick 2: A succeeds. The reference halts B (A is not the
    child it returned at before); stock py_trees restarts from A and leaves B's SUCCESS."""
    results = {}
    for name, make in [("stock", lambda c: py_trees.composites.Selector("F", memory=False, children=c)),
                       ("exact", lambda c: ReferenceSelector("F", c))]:  # fmt: skip
        b = Scripted("B", [PtStatus.SUCCESS])
        root = make([Scripted("A", [PtStatus.FAILURE, PtStatus.SUCCESS]), b])
        root.tick_once()
        root.tick_once()
        results[name] = b.status
    assert results == {"stock": PtStatus.SUCCESS, "exact": PtStatus.INVALID}
