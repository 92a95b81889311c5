"""The brick tower task: its world, leaves and fitness, its solved example, that it uses only
the public API, and that the same GP learns it."""

from __future__ import annotations

import ast
import json
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

import evobt
from evobt.engine import Leaf, Status
from evobt.genome import read_tree, tree_length
from evobt.learn.session import final_episode_seed
from evobt.rng import RandomStream
from evobt.tasks import load_task
from evobt.tasks.bricks import SOLVED_TREE, BricksTask
from evobt.tasks.bricks.behaviors import BrickLeaves
from evobt.tasks.bricks.clutter import SOLVED_TREE as CLUTTER_SOLVED_TREE
from evobt.tasks.bricks.task import brick_fitness
from evobt.tasks.bricks.world import GOAL, HELD, TABLE, TOWER, BrickFaults, BrickWorld

PACKAGE = Path(evobt.__file__).parent / "tasks" / "bricks"
PUBLIC = ("evobt.engine", "evobt.genome", "evobt.rng", "evobt.errors", "evobt.tasks.base", "evobt.tasks.planning",
          "evobt.tasks.bricks")
LEAVES = BrickLeaves(TOWER)
VOCABULARY, make_behavior = LEAVES.vocabulary, LEAVES.make_behavior


def world(pick_fail: float = 0.0, slip: float = 0.0, seed: int = 0) -> BrickWorld:
    return BrickWorld(BrickFaults(pick_fail, slip), RandomStream.for_episode(seed, 0))


# ----- the world -----


def test_pick_needs_an_empty_gripper_and_a_clear_brick() -> None:
    w = world()
    assert w.pick("blue") and w.where["blue"] == HELD and w.held == "blue"
    assert not w.pick("green")
    assert w.place(GOAL) and w.where["blue"] == GOAL
    assert w.pick("green") and w.place("blue")
    assert not w.pick("blue"), "blue has green on it"
    assert w.tower_height() == 2 and w.time == 4 + 3 + 1 + 4 + 3 + 1


def test_place_needs_a_held_brick_and_a_free_target() -> None:
    w = world()
    assert not w.place(GOAL)
    w.pick("red")
    assert not w.place("red")
    assert w.place(GOAL)
    w.pick("blue")
    assert not w.place(GOAL), "the goal spot is taken"
    assert w.place("red") and w.tower_height() == 0
    assert w.put_down() is False and w.where["blue"] == "red"


def test_a_deterministic_level_draws_nothing() -> None:
    w = world()
    before = w.stream.state
    for brick, target in (("blue", GOAL), ("green", "blue"), ("red", "green")):
        assert w.pick(brick) and w.place(target)
    assert w.stream.state == before and w.tower_height() == 3


def test_faults_fail_grasps_and_make_bricks_slip_back_to_the_table() -> None:
    always = world(pick_fail=1.0)
    assert not always.pick("blue") and always.where["blue"] == TABLE and always.time == 4
    slippery = world(slip=1.0)
    assert slippery.pick("blue") and not slippery.place(GOAL)
    assert slippery.where["blue"] == TABLE and slippery.held is None
    rates = []
    for seed in range(2000):
        w = world(pick_fail=0.2, seed=seed)
        rates.append(w.pick("green"))
    assert sum(rates) / len(rates) == pytest.approx(0.8, abs=0.03)


# ----- leaves and fitness -----


def test_actions_take_two_ticks_then_repeat_their_result_until_reset() -> None:
    w = world()
    pick, holding, place = (Leaf(make_behavior(token, w)) for token in ("pick_blue", "holding?", "place_at_goal"))
    assert pick.tick() == Status.RUNNING and w.held is None
    assert pick.tick() == Status.SUCCESS and w.held == "blue"
    assert holding.tick() == Status.SUCCESS
    assert pick.tick() == Status.SUCCESS and w.time == 4, "holding blue, the pick repeats its success"
    assert place.tick() == Status.RUNNING and place.tick() == Status.SUCCESS and w.where["blue"] == GOAL
    assert pick.tick() == Status.RUNNING, "blue is no longer held: the pick forgets its success and starts again"
    assert place.tick() == Status.SUCCESS and w.time == 7, "nothing is held: the place repeats without acting"


def test_every_leaf_has_a_behavior_and_conditions_answer_at_once() -> None:
    w = world()
    for token in VOCABULARY.leaves:
        behavior = make_behavior(token, w)
        behavior.initialise()
        status = behavior.update()
        assert status in (Status.SUCCESS, Status.FAILURE) if token.endswith("?") else status == Status.RUNNING
    assert len(VOCABULARY.conditions) == 22 and len(VOCABULARY.actions) == 8


def test_the_planning_conditions_say_what_is_held_clear_and_free() -> None:
    w = world()
    w.where.update(blue="red", green=HELD)

    def answers(*tokens: str) -> list[bool]:
        return [make_behavior(token, w).update() == Status.SUCCESS for token in tokens]

    assert answers("holding_green?", "holding_blue?", "hand_empty?", "holding?") == [True, False, False, True]
    assert answers("blue_clear?", "green_clear?", "red_clear?", "goal_free?") == [True, False, False, True]
    assert answers("red_on_table?", "blue_on_table?", "green_on_table?") == [True, False, False]
    checks = [make_behavior(token, w) for token in ("hand_empty?", "red_clear?", "goal_free?", "green_on_table?")]
    assert w.put_down() and w.pick("blue") and w.place(GOAL)
    assert [check.update() == Status.SUCCESS for check in checks] == [True, True, False, True], "read afresh"


def test_fitness_gives_credit_along_the_way() -> None:
    steps = []
    w = world()
    steps.append(brick_fitness(w, 10))
    for brick, target in (("blue", GOAL), ("green", "blue"), ("red", "green")):
        w.pick(brick)
        steps.append(brick_fitness(w, 10))
        w.place(target)
        steps.append(brick_fitness(w, 10))
    assert steps == sorted(steps) and len(set(steps)) == len(steps)
    assert brick_fitness(w, 10) - brick_fitness(w, 11) == 1.0


# ----- the task and its solved example -----


def test_pools_are_data_and_nest() -> None:
    task = BricksTask()
    necessary, distractors = task.pools["necessary"].leaves, task.pools["distractors"].leaves
    assert set(necessary) < set(distractors) and len(distractors) - len(necessary) == 9
    planning = task.pools["planning"].vocabulary
    assert set(necessary) < set(planning.leaves) and planning.actions == task.pools["necessary"].vocabulary.actions
    assert set(planning.conditions) - set(necessary) == {
        "holding_blue?", "holding_green?", "holding_red?", "hand_empty?", "blue_clear?", "green_clear?", "red_clear?",
        "goal_free?", "blue_on_table?", "green_on_table?", "red_on_table?"}
    assert evobt.check_task(task) == []


def test_the_solved_example_completes_every_deterministic_episode() -> None:
    result = evobt.evaluate(SOLVED_TREE, task="bricks", faults="deterministic", episodes=20)
    assert result.completed_fraction == 1.0
    assert result.fitness == [400 - 18 - 0.5 * 21] * 20 and tree_length(result.tree) == 18


@pytest.mark.parametrize(("level", "at_least"), [("noisy", 0.93), ("hard", 0.8)])
def test_the_solved_example_completes_most_noisy_episodes(level: str, at_least: float) -> None:
    result = evobt.evaluate(SOLVED_TREE, task="bricks", faults=level, episodes=1000, seed=3)
    assert at_least < result.completed_fraction < 1.0


def test_the_task_imports_only_the_public_api() -> None:
    for path in PACKAGE.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("evobt"):
                assert node.module.startswith(PUBLIC), f"{path.name} imports {node.module}"
            if isinstance(node, ast.Import):
                assert not any(alias.name.startswith("evobt") and not alias.name.startswith(PUBLIC)
                               for alias in node.names), path.name


def test_the_registry_knows_bricks() -> None:
    task = load_task("bricks")
    assert isinstance(task, BricksTask) and task.default_faults == "noisy" and task.noise_free("deterministic")
    assert not task.noise_free("noisy")
    read_tree(SOLVED_TREE, task.vocabulary)


@pytest.mark.parametrize(("name", "solved"), [("bricks", SOLVED_TREE), ("bricks-clutter", CLUTTER_SOLVED_TREE)])
def test_a_brick_task_pickles_and_scores_the_same_after(name: str, solved: str) -> None:
    """Tasks are sent to other processes pickled; the leaves' table of makers goes with them."""
    task = load_task(name)
    copy = pickle.loads(pickle.dumps(task))
    tree = read_tree(solved, task.vocabulary)
    for episode in range(20):
        assert (copy.score_episode(tree, "noisy", RandomStream.for_episode(3, episode))
                == task.score_episode(tree, "noisy", RandomStream.for_episode(3, episode)))


# ----- the same GP learns it -----


def learn(tmp_path: Path, *flags: str) -> tuple[dict, dict]:
    folder = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "learn", "--task", "bricks", "--seed", "0", "--out", str(folder), "--quiet",
         *flags],
        capture_output=True, text=True, timeout=300, check=False,
    )
    assert result.returncode == 0, result.stderr
    return (json.loads((folder / "best.json").read_text()), json.loads((folder / "final.json").read_text()))


def test_learning_builds_the_tower_in_every_deterministic_episode(tmp_path: Path) -> None:
    best, final = learn(tmp_path, "--faults", "deterministic", "--generations", "150")
    assert final["success_rate"] == 1.0
    assert best["fitness"] >= evobt.evaluate(SOLVED_TREE, task="bricks", faults="deterministic").fitness_mean


def test_learning_on_the_noisy_level_matches_the_solved_example(tmp_path: Path) -> None:
    """The paper's GP: the racing search spends far more episodes, slow with a simulator in Python."""
    best, final = learn(tmp_path, "--preset", "paper", "--generations", "300")
    example = evobt.evaluate(SOLVED_TREE, task="bricks", faults="noisy", episodes=final["episodes"],
                             seed=final_episode_seed(0))
    assert final["success_rate"] >= example.completed_fraction - 0.02
