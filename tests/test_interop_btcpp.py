"""The ``btcpp`` engine: exported XML ticked by BehaviorTree.CPP itself, on evobt's simulator."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from evobt import evaluate
from evobt.engine.build import build_tree
from evobt.engine.episode import run_episode
from evobt.evaluate.evaluators import available_engines, get_evaluator
from evobt.export.btcpp import to_btcpp_xml
from evobt.interop.agreement import REFERENCE_SOLUTIONS, measure, mutated_trees, random_trees
from evobt.interop.btcpp_engine import BtcppRunner
from evobt.rng import RandomStream
from evobt.tasks.pickplace.behaviors import make_behavior
from evobt.tasks.pickplace.pools import pool
from evobt.tasks.pickplace.scoring import score_episodes
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.simulator import PickPlaceWorld

VALUES = json.loads((Path(__file__).parent / "data" / "reference-values.json").read_text(encoding="utf-8"))
TABLE = {  # the core issue's reference values (deterministic, 20 episodes)
    REFERENCE_SOLUTIONS[0][0]: -15.014,
    REFERENCE_SOLUTIONS[1][0]: -25.014,
    REFERENCE_SOLUTIONS[2][0]: -24.194,
    REFERENCE_SOLUTIONS[3][0]: -35.043,
}
LEVELS = [("deterministic", 0.0, 20), ("stoch3", 0.0, 50), ("stoch4", 0.0, 50), ("safety", 150.0, 50)]


@pytest.mark.parametrize(("tree", "scenario"), REFERENCE_SOLUTIONS, ids=["fig1", "safe", "scenario2", "scenario3"])
def test_the_reference_solutions_run_to_completion_in_btcpp(tree: str, scenario: int) -> None:
    btcpp = evaluate(tree, scenario=scenario, episodes=20, engine="btcpp")
    reference = evaluate(tree, scenario=scenario, episodes=20, engine="reference")
    assert btcpp.completed_fraction == 1.0
    assert btcpp.fitness_mean == pytest.approx(reference.fitness_mean, rel=0.01)
    assert btcpp.fitness_mean == pytest.approx(TABLE[tree], abs=0.05)


@pytest.mark.parametrize(("faults", "delta", "episodes"), LEVELS)
def test_the_trees_of_the_authors_values_score_identically(faults: str, delta: float, episodes: int) -> None:
    key = {"deterministic": "deterministic", "stoch3": "stoch3", "stoch4": "stoch4", "safety": "safety_delta150"}
    settings = PickPlaceSettings.of(1, faults, delta)
    reference, btcpp = get_evaluator("reference"), get_evaluator("btcpp")
    for entry in VALUES[key[faults]]:
        tree = tuple(entry["tree"].split())
        ours = btcpp.score(tree, settings, 7, range(episodes))
        assert ours == reference.score(tree, settings, 7, range(episodes)), entry["tree"]


def test_btcpp_agrees_exactly_with_the_reference_on_1000_random_trees() -> None:
    result = measure(random_trees(1000, seed=2), "btcpp", PickPlaceSettings.of(1, "stoch3"), seed=3, episodes=5)
    assert result.trees == 1000
    assert result.identical == 1000, result.differing[:3]


@pytest.mark.parametrize("scenario", [1, 3])
def test_btcpp_agrees_exactly_on_near_solutions(scenario: int) -> None:
    bases = [tuple(text.split()) for text, s in REFERENCE_SOLUTIONS if s == scenario]
    trees = mutated_trees(bases, 150, seed=scenario, vocabulary=pool(f"scenario{scenario}").vocabulary)
    result = measure(trees, "btcpp", PickPlaceSettings.of(scenario, "stoch3"), seed=4, episodes=5)
    assert result.completing >= 5  # some of them still do the task
    assert result.identical == 150, result.differing[:3]


def test_btcpp_with_non_reactive_nodes_is_seen_to_differ() -> None:
    """The comparison can fail: BT.CPP's memory-keeping Sequence/Fallback change scores."""
    runner = BtcppRunner()
    settings = PickPlaceSettings.of(1, "stoch3")
    reference = get_evaluator("reference")
    differing = 0
    trees = random_trees(200, seed=8)
    for tree in trees:
        xml = to_btcpp_xml(tree).replace("ReactiveSequence", "Sequence").replace("ReactiveFallback", "Fallback")
        scores = score_episodes(tree, settings, 0, range(5), lambda world, xml=xml: runner.play(xml, world))
        differing += scores != reference.score(tree, settings, 0, range(5))
    assert differing > 20


def test_every_leaf_instance_has_its_own_behavior() -> None:
    runner = BtcppRunner()
    world = PickPlaceWorld([0], PickPlaceSettings.of(1).faults, RandomStream.for_episode(0, 0))
    runner.play(to_btcpp_xml(("s(", "localise", "localise", "up", "up", ")")), world)
    assert len(runner.behaviors) == 4
    assert world.localised


def test_the_cli_evaluates_with_btcpp() -> None:
    tree = REFERENCE_SOLUTIONS[0][0]
    outputs = []
    for engine in ("btcpp", "reference"):
        done = subprocess.run(
            [sys.executable, "-m", "evobt", "evaluate", tree, "--engine", engine, "--faults", "stoch3", "--json"],
            capture_output=True, text=True, timeout=120, check=True,
        )  # fmt: skip
        outputs.append(json.loads(done.stdout))
    assert outputs[0] == outputs[1]
    assert outputs[0]["completed_fraction"] > 0.8


def test_importing_evobt_does_not_import_the_optional_packages() -> None:
    code = "import sys, evobt, evobt.cli; print('behaviortreepy' in sys.modules, 'py_trees' in sys.modules)"
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.split() == ["False", "False"]
    assert {"btcpp", "pytrees", "pytrees-exact"} <= set(available_engines())


def test_a_missing_package_makes_the_engine_a_one_line_error() -> None:
    code = (
        "import sys; sys.modules['behaviortreepy'] = None\n"
        "from evobt.cli import main\n"
        "sys.exit(main(['evaluate', 's( tuck )', '--engine', 'btcpp']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False)
    assert done.returncode == 2
    assert done.stderr.startswith("error: engine 'btcpp' is not installed")
    assert len(done.stderr.splitlines()) == 1


class _Recording:
    """A behavior that logs each call, to compare what two engines ask of their leaves."""

    def __init__(self, behavior, token: str, log: list) -> None:
        self.behavior, self.token, self.log = behavior, token, log

    def initialise(self) -> None:
        self.log.append(("initialise", self.token))
        self.behavior.initialise()

    def update(self):
        result = self.behavior.update()
        self.log.append(("update", self.token, result))
        return result


class _RecordingRunner(BtcppRunner):
    def __init__(self, log: list) -> None:
        super().__init__()
        self.log = log

    def _behavior(self, node, token):
        if node.uid() not in self.behaviors:
            self.behaviors[node.uid()] = _Recording(make_behavior(token, self.world), token, self.log)
        return self.behaviors[node.uid()]


def test_btcpp_calls_the_leaves_exactly_as_the_reference_engine_does() -> None:
    """Same leaves ticked, in the same order, with ``initialise`` on the same ticks."""
    faults = PickPlaceSettings.of(1, "stoch3").faults
    for index, tree in enumerate(random_trees(300, seed=12)):
        reference_log: list = []
        w = PickPlaceWorld([0], faults, RandomStream.for_episode(index, 0))
        recorded = lambda token, w=w, log=reference_log: _Recording(make_behavior(token, w), token, log)
        run_episode(build_tree(tree, recorded))
        btcpp_log: list = []
        _RecordingRunner(btcpp_log).play(
            to_btcpp_xml(tree), PickPlaceWorld([0], faults, RandomStream.for_episode(index, 0))
        )
        assert btcpp_log == reference_log, " ".join(tree)


# Best trees of `evobt learn --generations 4000` (seed 0): deterministic, then stoch3.
LEARNED = (
    "f( cube0_placed? s( up localise have_block? move_place down place ) s( tuck move_pick0 down pick ) )",
    "s( localise f( have_block? up ) f( have_block? tuck ) down move_pick0 pick have_block? up have_block? "
    "move_place )",
)


@pytest.mark.parametrize("engine", ["btcpp", "pytrees", "pytrees-exact"])
@pytest.mark.parametrize("faults", ["deterministic", "stoch3", "stoch4"])
def test_learned_trees_score_the_same_in_every_engine(engine: str, faults: str) -> None:
    for tree in LEARNED:
        ours = evaluate(tree, faults=faults, episodes=100, engine=engine)
        reference = evaluate(tree, faults=faults, episodes=100, engine="reference")
        assert (ours.fitness, ours.completed) == (reference.fitness, reference.completed)
        assert ours.fitness_mean == pytest.approx(reference.fitness_mean, rel=0.01)
    assert evaluate(LEARNED[0], episodes=20, engine=engine).completed_fraction == 1.0
