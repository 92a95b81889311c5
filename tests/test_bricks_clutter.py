"""The cluttered four-brick task: its starts, faults and leaves, and that a tree planned for
the tidy start is stuck where a brick is in the way while its robust example is not."""

from __future__ import annotations

from collections import Counter

import pytest

import evobt
from evobt.engine import Status, build_tree, run_episode
from evobt.genome import read_tree
from evobt.rng import RandomStream
from evobt.tasks import load_task
from evobt.tasks.bricks import ClutteredBricksTask
from evobt.tasks.bricks.clutter import FAULT_LEVELS, SOLVED_TREE
from evobt.tasks.bricks.world import GOAL, HELD, TABLE, BrickFaults, BrickWorld

TASK = ClutteredBricksTask()
TOWER = ("blue", "green", "red", "yellow")
NOMINAL_TREE = (
    "f( tower_done? s( f( blue_at_goal? s( pick_blue place_at_goal ) ) "
    "f( green_on_blue? s( pick_green place_on_blue ) ) "
    "f( red_on_green? s( pick_red place_on_green ) ) f( yellow_on_red? s( pick_yellow place_on_red ) ) ) )"
)
"""The bricks task's solved example for four bricks: what a plan for the tidy start looks like."""


def world(level: str = "deterministic", seed: int = 0, **faults: float) -> BrickWorld:
    return BrickWorld(BrickFaults(**faults) if faults else FAULT_LEVELS[level], RandomStream.for_episode(seed, 0),
                      TOWER)


def completes(tree: str, where: dict[str, str]) -> bool:
    """Whether ``tree`` finishes the tower from this start, without faults."""
    start = BrickWorld(BrickFaults(), RandomStream(0), TOWER, dict(where))
    root = build_tree(read_tree(tree, TASK.vocabulary), lambda token: TASK.make_behavior(token, start))
    run_episode(root, TASK.limits)
    return start.tower_done()


# ----- starts, faults and leaves -----


def test_the_deterministic_start_is_tidy_and_draws_nothing() -> None:
    w = world()
    assert w.where == dict.fromkeys(TOWER, TABLE) and w.stream.state == RandomStream.for_episode(0, 0).state


def test_a_cluttered_start_draws_one_brick_and_its_place() -> None:
    layouts = Counter()
    for seed in range(3200):
        w = world("cluttered", seed)
        stream = RandomStream.for_episode(seed, 0)
        stream.next_u64(), stream.next_u64()
        assert w.stream.state == stream.state, "two draws"
        moved = [(brick, place) for brick, place in w.where.items() if place != TABLE]
        assert len(moved) == 1 and moved[0][1] in (GOAL, *TOWER)
        layouts[moved[0]] += 1
    assert len(layouts) == 16 and all(150 < count < 250 for count in layouts.values())


def test_grasps_fail_and_placed_bricks_slip_back_to_the_table() -> None:
    w = world(pick_fail=1.0)
    assert not w.pick("yellow") and w.where["yellow"] == TABLE and w.time == 4
    w = world(slip=1.0)
    w.where.update(blue=GOAL, green="blue", red="green")
    assert w.tower_height() == 3 and w.pick("yellow") and not w.place("red")
    assert w.where["yellow"] == TABLE and w.held is None and w.tower_height() == 3
    w = world()
    w.where.update(blue=GOAL, green="blue", red="green")
    assert w.pick("yellow") and w.place("red") and w.tower_done()


def test_the_leaves_name_all_four_bricks() -> None:
    vocabulary = TASK.vocabulary
    assert len(vocabulary.conditions) == 32 and len(vocabulary.actions) == 10
    w = world()
    w.where.update(yellow="blue", red=HELD)
    answers = {token: TASK.make_behavior(token, w).update() == Status.SUCCESS
               for token in ("yellow_on_blue?", "blue_clear?", "yellow_clear?", "holding_red?", "yellow_on_table?")}
    assert answers == {"yellow_on_blue?": True, "blue_clear?": False, "yellow_clear?": True, "holding_red?": True,
                       "yellow_on_table?": False}
    assert "place_on_yellow" in vocabulary.actions and "yellow_on_red?" in vocabulary.conditions


def test_the_registry_knows_the_cluttered_task_and_its_check_is_clean() -> None:
    task = load_task("bricks-clutter")
    assert isinstance(task, ClutteredBricksTask) and task.default_faults == "noisy" and task.default_pool == "necessary"
    assert [level for level in task.fault_levels if task.noise_free(level)] == ["deterministic"]
    assert set(task.pools["necessary"].leaves) < set(task.pools["planning"].leaves)
    assert {"put_down", "green_on_table?", "red_on_table?", "yellow_on_table?"} <= set(task.pools["necessary"].leaves)
    assert task.limits.max_failures == 10
    assert evobt.check_task(task) == []


# ----- the robust example and a plan for the tidy start -----


LAYOUTS = [(brick, place) for brick in TOWER for place in (GOAL, *TOWER) if place != brick]
IN_THE_WAY = [(brick, place) for brick, place in LAYOUTS
              if place == GOAL and brick != "blue" or place in TOWER and TOWER.index(place) < TOWER.index(brick)]


def test_a_plan_for_the_tidy_start_is_stuck_exactly_where_a_brick_is_in_the_way() -> None:
    assert len(IN_THE_WAY) == 9
    stuck = [(brick, place) for brick, place in LAYOUTS
             if not completes(NOMINAL_TREE, {**dict.fromkeys(TOWER, TABLE), brick: place})]
    assert stuck == IN_THE_WAY


def test_the_robust_example_completes_every_cluttered_start() -> None:
    for brick, place in LAYOUTS:
        assert completes(SOLVED_TREE, {**dict.fromkeys(TOWER, TABLE), brick: place}), (brick, place)


def test_clearing_a_brick_without_a_guard_repeats_for_ever() -> None:
    """An action sequence run unconditionally before the pick it enables (``pick_green
    put_down`` before ``pick_blue``) starts over whenever it is ticked anew."""
    unguarded = NOMINAL_TREE.replace("s( pick_blue place_at_goal )", "s( pick_green put_down pick_blue place_at_goal )")
    guarded = NOMINAL_TREE.replace("s( pick_blue place_at_goal )",
                                   "s( f( green_on_table? s( pick_green put_down ) ) pick_blue place_at_goal )")
    green_on_blue = {**dict.fromkeys(TOWER, TABLE), "green": "blue"}
    assert not completes(unguarded, green_on_blue) and completes(guarded, green_on_blue)


@pytest.mark.parametrize(("level", "robust", "nominal"), [
    ("deterministic", (1.0, 1.0), (1.0, 1.0)),
    ("cluttered", (1.0, 1.0), (0.4, 0.5)),
    ("noisy", (0.99, 1.0), (0.4, 0.5)),
    ("hard", (0.95, 0.99), (0.38, 0.5)),
])
def test_the_robust_example_and_the_plan_for_the_tidy_start_on_every_level(
        level: str, robust: tuple[float, float], nominal: tuple[float, float]) -> None:
    for tree, (low, high) in ((SOLVED_TREE, robust), (NOMINAL_TREE, nominal)):
        result = evobt.evaluate(tree, task=TASK, faults=level, episodes=1000, seed=3)
        assert low <= result.completed_fraction <= high, (tree, level, result.completed_fraction)


def test_the_threshold_lies_between_an_unfinished_and_the_robust_tower() -> None:
    robust = evobt.evaluate(SOLVED_TREE, task=TASK, faults="noisy", episodes=200)
    assert 300 + 25 < TASK.fitness_threshold < robust.fitness_mean
