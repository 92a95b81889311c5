"""The engine's fast path (flat trees, the compiled and the Python tick loop) against the
readable node engine, its definition: the same outcome episode for episode, the same calls
to the behaviors in the same order, the same errors.

Trees: every leaf alone, random trees as the GP makes them from every pool, trees that
break the GP's structural rules, deep ones, and near-copies of a working tree; every
fault level; the two brick tasks, a small task of the tutorial's kind, and a task whose
behaviors write down every call made to them.
"""

from __future__ import annotations

import random
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from evobt.engine import EpisodeLimits, Status
from evobt.engine.flat import COMPILED, flat_tree
from evobt.engine.leaves import Condition, TwoTickAction
from evobt.genome.forms import read_tree
from evobt.genome.tokens import Tree, Vocabulary, tree_length
from evobt.gp.paper.operators import Operators
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool, SimulatorTask
from evobt.tasks.bricks import SOLVED_TREE, BricksTask, ClutteredBricksTask
from evobt.tasks.bricks.clutter import SOLVED_TREE as CLUTTER_SOLVED_TREE
from tree_samples import deep_tree, mutants, wild_trees

S, F, R, INVALID = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID
compiled_only = pytest.mark.skipif(not COMPILED, reason="the compiled tick loop is not built")


# ----- a task of the tutorial's kind: plain Python leaves, one of them running for a while -----


class Kitchen:
    def __init__(self, slip: float, stream: RandomStream) -> None:
        self.slip, self.stream = slip, stream
        self.holding = self.on_shelf = self.door_open = False
        self.time = 0

    def grasp(self) -> bool:
        self.time += 2
        if self.holding or self.stream.random() < self.slip:
            return False
        self.holding, self.on_shelf = True, False
        return True

    def place_on_shelf(self) -> bool:
        self.time += 1
        self.on_shelf = self.door_open and (self.on_shelf or self.holding)
        self.holding = self.holding and not self.on_shelf
        return self.on_shelf

    def wave(self) -> bool:
        self.time += 1
        return True


class Answer:
    """Done in one tick: SUCCESS when ``answer()`` is true."""

    def __init__(self, answer: Callable[[], bool]) -> None:
        self.answer = answer

    def initialise(self) -> None:
        pass

    def update(self) -> Status:
        return Status.SUCCESS if self.answer() else Status.FAILURE


class OpenDoor:
    """RUNNING for one to three ticks (drawn when it starts), then SUCCESS; a halt keeps the count."""

    def __init__(self, kitchen: Kitchen) -> None:
        self.kitchen = kitchen
        self.left = 0

    def initialise(self) -> None:
        if self.left == 0:
            self.left = 1 + self.kitchen.stream.below(3)

    def update(self) -> Status:
        self.kitchen.time += 1
        self.left -= 1
        if self.left > 0:
            return Status.RUNNING
        self.kitchen.door_open = True
        return Status.SUCCESS


class ShelfTask(SimulatorTask):
    name = "shelf"
    vocabulary = Vocabulary(("holding?", "cup_on_shelf?", "door_open?"), ("grasp", "place_on_shelf", "open_door",
                                                                         "wave"))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = {"deterministic": 0.0, "slippery": 0.3}
    default_faults = "slippery"

    def reset(self, slip: float, stream: RandomStream) -> Kitchen:
        return Kitchen(slip, stream)

    def make_behavior(self, token: str, kitchen: Kitchen) -> Any:
        if token == "open_door":
            return OpenDoor(kitchen)
        return Answer({"holding?": lambda: kitchen.holding, "cup_on_shelf?": lambda: kitchen.on_shelf,
                       "door_open?": lambda: kitchen.door_open, "grasp": kitchen.grasp,
                       "place_on_shelf": kitchen.place_on_shelf, "wave": kitchen.wave}[token])

    def outcome(self, kitchen: Kitchen, tree: Tree, ticks: int) -> EpisodeOutcome:
        fitness = 100 * kitchen.on_shelf + 20 * kitchen.holding - tree_length(tree) - kitchen.time
        return EpisodeOutcome(fitness, kitchen.on_shelf, kitchen.time, ticks)


SHELF_SOLVED = "f( cup_on_shelf? s( f( door_open? open_door ) f( holding? grasp ) place_on_shelf ) )"


# ----- a task whose behaviors write down every call, with statuses drawn from the stream -----


class Journal:
    """One episode's world: the calls made so far, and the stream that decides each answer."""

    def __init__(self, odd_values: tuple[object, ...], stream: RandomStream) -> None:
        self.odd_values = odd_values
        self.stream = stream
        self.calls: list[tuple[str, str]] = []

    def note(self, token: str, call: str) -> None:
        self.calls.append((token, call))

    def draw(self, token: str, call: str) -> bool:
        self.note(token, call)
        return self.stream.random() < 0.5


class Scripted:
    """A plain behavior: RUNNING, SUCCESS or FAILURE as the stream says, noting each call."""

    def __init__(self, token: str, journal: Journal) -> None:
        self.token, self.journal = token, journal

    def initialise(self) -> None:
        self.journal.note(self.token, "initialise")

    def update(self) -> Status:
        self.journal.note(self.token, "update")
        return (R, R, S, F)[self.journal.stream.below(4)]


class Odd(Scripted):
    """Returns values that are not Statuses, from the level's list."""

    def update(self) -> Any:
        self.journal.note(self.token, "update")
        values = self.journal.odd_values
        return values[self.journal.stream.below(len(values))] if values else R


class JournalTask(SimulatorTask):
    """Leaves of four kinds: the engine's Condition and TwoTickAction, plain behaviors and
    behaviors that return other values; its levels differ in those values."""

    name = "journal"
    vocabulary = Vocabulary(("c1?", "c2?", "c3?"), ("a1", "a2", "p1", "p2", "odd"))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = {
        "statuses": (),
        "numbers": (0, 1, 2, 3, 2.0, True, False),
        "others": (None, "SUCCESS", (), Status.INVALID, 7),
    }
    default_faults = "statuses"
    limits = EpisodeLimits(max_ticks=40, max_failures=6, successes_in_a_row=3)

    def reset(self, odd_values: tuple[object, ...], stream: RandomStream) -> Journal:
        return Journal(odd_values, stream)

    def make_behavior(self, token: str, journal: Journal) -> Any:
        journal.note(token, "made")
        if token.endswith("?"):
            return Condition(lambda: journal.draw(token, "check"))
        if token.startswith("a"):
            return TwoTickAction(lambda: journal.draw(token, "reset_rule"), lambda: journal.draw(token, "perform"))
        return Odd(token, journal) if token == "odd" else Scripted(token, journal)

    def outcome(self, journal: Journal, tree: Tree, ticks: int) -> EpisodeOutcome:
        return EpisodeOutcome(float(len(journal.calls)), bool(ticks % 2), float(journal.stream.state % 1000), ticks)


# ----- the three ways to play an episode -----


def stream(seed: int, episode: int) -> RandomStream:
    return RandomStream.for_episode(seed, episode)


def on_flat(task: SimulatorTask, tree: Tree, faults: str, episode_stream: RandomStream,
            compiled: bool) -> tuple[Any, EpisodeOutcome]:
    world = task.reset(task.fault_levels[faults], episode_stream)
    flat = flat_tree(tree)
    assert flat is not None
    ticks = flat.play([task.make_behavior(token, world) for token in flat.leaves], task.limits, compiled=compiled)
    return world, task.outcome(world, tree, ticks)


def key(outcome: EpisodeOutcome) -> tuple[float, bool, float, int]:
    return outcome.fitness, outcome.completed, outcome.time, outcome.ticks


def trees_for(task: SimulatorTask, solved: str, seed: int) -> list[Tree]:
    """Every leaf alone, GP trees of every pool, rule-breaking trees, deep trees, near-copies of ``solved``."""
    leaves = task.vocabulary.leaves
    trees: list[Tree] = [(leaf,) for leaf in leaves]
    for number, pool in enumerate(task.pools.values()):
        operators = Operators(pool.vocabulary.conditions, pool.vocabulary.actions, RandomStream(seed + number))
        trees += [operators.random_tree(length) for length in range(2, 41)]
    trees += wild_trees(seed, leaves, 30)
    rng = random.Random(seed)
    trees += [deep_tree(rng, leaves, depth) for depth in (12, 60, 300)]
    solved_tree = read_tree(solved, task.vocabulary)
    return [*trees, solved_tree, *mutants(solved_tree, seed, leaves, 15)]


TASKS = {
    "bricks": (BricksTask(), SOLVED_TREE),
    "bricks-clutter": (ClutteredBricksTask(), CLUTTER_SOLVED_TREE),
    "shelf": (ShelfTask(), SHELF_SOLVED),
}
EPISODES = 3


@pytest.mark.parametrize("name", TASKS)
def test_every_episode_has_the_outcome_of_the_node_engine(name: str) -> None:
    task, solved = TASKS[name]
    trees = trees_for(task, solved, seed=len(name))
    compared = 0
    for faults in task.fault_levels:
        for number, tree in enumerate(trees):
            for episode in range(EPISODES):
                episode_seed = number * EPISODES + episode
                expected = key(task.score_episode_on_nodes(tree, faults, stream(5, episode_seed)))
                assert key(task.score_episode(tree, faults, stream(5, episode_seed))) == expected, (faults, tree)
                python = task.score_episode_on_flat(tree, faults, stream(5, episode_seed), compiled=False)
                assert key(python) == expected, ("python loop", faults, tree)
                compared += 1
    assert compared == len(task.fault_levels) * len(trees) * EPISODES


@compiled_only
@pytest.mark.parametrize("faults", list(JournalTask.fault_levels))
def test_the_behaviors_see_the_same_calls_in_the_same_order(faults: str) -> None:
    task = JournalTask()
    trees = trees_for(task, "f( c1? s( a1 p1 ) f( c2? odd ) a2 )", seed=3)
    ended_by = set()
    for number, tree in enumerate(trees):
        for episode in range(4):
            nodes_world = task.reset(task.fault_levels[faults], stream(9, number * 4 + episode))
            nodes_outcome = task._play_on_nodes(nodes_world, tree)
            ended_by.add(nodes_outcome.ticks == task.limits.max_ticks)
            for compiled in (True, False):
                world, outcome = on_flat(task, tree, faults, stream(9, number * 4 + episode), compiled)
                assert world.calls == nodes_world.calls, (compiled, tree)
                assert key(outcome) == key(nodes_outcome)
    assert ended_by == {True, False}


# ----- the tick semantics on small trees, in the flat encoding -----


def test_the_flat_form_numbers_nodes_in_token_order_with_the_ends_of_their_subtrees() -> None:
    flat = flat_tree(("f(", "a?", "s(", "b", "c", ")", "d", ")"))
    assert flat is not None
    assert flat.kinds == (2, 0, 1, 0, 0, 0)
    assert flat.ends == (6, 2, 5, 4, 5, 6)
    assert flat.leaves == ("a?", "b", "c", "d")
    assert flat_tree(("f(", "a?", "s(", "b", "c", ")", "d", ")")) is flat, "flattened once, then kept"
    assert flat_tree(["b"]).leaves == ("b",)


MALFORMED = [(), ("s(",), ("s(", ")"), (")",), ("wave", "grasp"), ("s(", "wave", ")", ")"),
             ("s(", "wave", ")", "grasp"), ("s(", "f(", ")", "wave", ")")]


@pytest.mark.parametrize("tree", [*MALFORMED, ("s(", "wave", "nothing", ")"), (["unhashable"],)])
def test_a_malformed_tree_or_an_unknown_leaf_fails_as_on_the_node_engine(tree: tuple[Any, ...]) -> None:
    task = ShelfTask()
    with pytest.raises(Exception) as on_nodes:
        task.score_episode_on_nodes(tree, "deterministic", stream(0, 0))
    with pytest.raises(type(on_nodes.value)) as fast:
        task.score_episode(tree, "deterministic", stream(0, 0))
    assert str(fast.value) == str(on_nodes.value)
    assert (flat_tree(tree) is None) == (tree in MALFORMED or tree == (["unhashable"],))


class Failing:
    """A behavior that misbehaves in the named call on its ``after``-th update."""

    def __init__(self, journal: Journal, way: str, after: int) -> None:
        self.journal, self.way, self.after = journal, way, after
        self.updates = 0

    def initialise(self) -> None:
        self.journal.note("failing", "initialise")
        if self.way == "initialise" and self.updates == self.after:
            raise RuntimeError("initialise broke")

    def update(self) -> Any:
        self.journal.note("failing", "update")
        self.updates += 1
        if self.updates <= self.after:
            return F
        if self.way == "update":
            raise KeyError("update broke")
        if self.way == "compare":
            return Uncomparable()
        return R


class Uncomparable:
    def __eq__(self, other: object) -> bool:
        raise TypeError("cannot compare")

    __hash__ = None  # type: ignore[assignment]


class Missing:
    """Has update but no initialise."""

    def update(self) -> Status:
        return S


def episode_error(play: Callable[[Journal], object]) -> tuple[type, str, list[tuple[str, str]]]:
    journal = Journal((), stream(1, 1))
    with pytest.raises(Exception) as raised:
        play(journal)
    return type(raised.value), str(raised.value), journal.calls


@pytest.mark.parametrize("way", ["initialise", "update", "compare", "missing", "check", "reset_rule", "perform"])
@pytest.mark.parametrize("compiled", [pytest.param(True, marks=compiled_only), False])
def test_a_behavior_that_raises_ends_the_episode_with_the_same_error(way: str, compiled: bool) -> None:
    from evobt.engine import build_tree, run_episode

    tree = ("f(", "c?", "s(", "x", "act", ")", ")")

    def behaviors(journal: Journal) -> dict[str, Any]:
        def broken(call: str) -> Callable[[], bool]:
            def answer() -> bool:
                journal.note("engine", call)
                if call == way and len(journal.calls) > 6:
                    raise ValueError(f"{call} broke")
                return False
            return answer

        failing = Missing() if way == "missing" else Failing(journal, way, after=2)
        return {"c?": Condition(broken("check")), "x": TwoTickAction(broken("reset_rule"), lambda: True),
                "act": TwoTickAction(lambda: True, broken("perform")) if way == "perform" else failing}

    def on_nodes(journal: Journal) -> object:
        made = behaviors(journal)
        return run_episode(build_tree(tree, made.__getitem__), EpisodeLimits(max_failures=50))

    def flat(journal: Journal) -> object:
        made = behaviors(journal)
        flat_form = flat_tree(tree)
        return flat_form.play([made[token] for token in flat_form.leaves], EpisodeLimits(max_failures=50), compiled)

    assert episode_error(flat) == episode_error(on_nodes)


def test_a_root_leaf_returning_other_values_counts_as_on_the_node_engine() -> None:
    from evobt.engine import build_tree, run_episode

    for values in ((None, S, S), (2.0, 2, S), (True, F, 3), ("x", 0, S)):
        class Returns:
            def __init__(self, left: tuple[object, ...] = values) -> None:
                self.left = list(left)

            def initialise(self) -> None:
                pass

            def update(self) -> object:
                return self.left.pop(0) if self.left else F

        expected = run_episode(build_tree(("a",), lambda token: Returns()), EpisodeLimits())
        flat = flat_tree(("a",))
        assert flat.play([Returns()], EpisodeLimits(), compiled=False) == expected
        if COMPILED:
            assert flat.play([Returns()], EpisodeLimits(), compiled=True) == expected


def test_limits_that_are_not_whole_numbers_take_the_python_loop_with_the_same_result() -> None:
    from evobt.engine import build_tree, run_episode

    limits = EpisodeLimits(max_ticks=7.5, max_failures=2.0, successes_in_a_row=10**30)  # type: ignore[arg-type]
    tree = ("s(", "a", "b", ")")

    def make(token: str) -> Scripted:
        return Scripted(token, Journal((), stream(2, 0)))

    expected = run_episode(build_tree(tree, make), limits)
    assert flat_tree(tree).play([make("a"), make("b")], limits) == expected
    huge = EpisodeLimits(max_ticks=10**30, max_failures=-(10**30), successes_in_a_row=2)
    assert flat_tree(tree).play([make("a"), make("b")], huge) == run_episode(build_tree(tree, make), huge)


def test_behaviors_must_match_the_leaves() -> None:
    with pytest.raises(ValueError, match="2 leaves need as many behaviors, not 1"):
        flat_tree(("s(", "a", "b", ")")).play([Missing()], EpisodeLimits())


@compiled_only
def test_the_compiled_program_refuses_shapes_that_are_not_one_tree() -> None:
    from evobt.engine import _tick

    always = Condition(lambda: True)
    assert _tick.Program(bytes((1, 0, 0)), (3, 2, 3)).play([always, always], EpisodeLimits()) == 2
    for kinds, ends in (((1,), (1,)), ((0, 0), (1, 2)), ((1, 0), (2, 3)), ((1, 0, 0), (3, 3, 3)), ((5,), (1,)),
                        ((0,), (1, 2)), ((), ())):
        with pytest.raises(ValueError):
            _tick.Program(bytes(kinds), ends)


# ----- without the compiled loop -----


def test_without_the_compiled_loop_episodes_run_in_python_with_the_same_outcomes() -> None:
    """The compiled module made unimportable, in a fresh process: evobt still scores
    episodes, on the Python loop, and they are those of the node engine."""
    program = """
import sys
sys.modules["evobt.engine._tick"] = None
from evobt.engine import flat
from evobt.rng import RandomStream
from evobt.tasks.bricks import ClutteredBricksTask
from evobt.tasks.bricks.clutter import SOLVED_TREE
from evobt.genome.forms import read_tree
task = ClutteredBricksTask()
tree = read_tree(SOLVED_TREE, task.vocabulary)
same = all(task.score_episode(tree, "noisy", RandomStream.for_episode(0, k))
           == task.score_episode_on_nodes(tree, "noisy", RandomStream.for_episode(0, k)) for k in range(30))
try:
    flat.flat_tree(tree).play([], task.limits, compiled=True)
except ImportError as exc:
    refused = str(exc)
print(flat.COMPILED, flat.flat_tree(tree).program, same, refused)
"""
    done = subprocess.run([sys.executable, "-c", program], capture_output=True, text=True, check=True,
                          cwd=Path(__file__).parent)
    assert done.stdout.split(" ", 3)[:3] == ["False", "None", "True"]
    assert "the compiled tick loop is not built" in done.stdout
