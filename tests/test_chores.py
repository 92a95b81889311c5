"""The chores (dishes, restock, assembly): their transitions, what the robot last saw, the
world undoing work, and that each robust hand-written tree completes every episode."""

from __future__ import annotations

import pickle

import pytest

import evobt
from evobt.engine import Status, build_tree, run_episode
from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome import read_tree
from evobt.rng import RandomStream
from evobt.tasks import load_task
from evobt.tasks.chores import AssemblyTask, DishesTask, RestockTask, dishes, restock
from evobt.tasks.chores.assembly import Cell, CellFaults
from evobt.tasks.chores.dishes import DishFaults, Kitchen
from evobt.tasks.chores.restock import Shop, ShopFaults

SOLVED = [(DishesTask(), dishes.SOLVED_TREE), (RestockTask(), restock.SOLVED_TREE)] + [
    (AssemblyTask(steps), AssemblyTask(steps).solved_tree) for steps in (3, 6, 9)
]


def stream(seed: int = 0) -> RandomStream:
    return RandomStream.for_episode(seed, 0)


def tick(task, world, token: str, ticks: int = 2) -> Status:
    """``token``'s leaf ticked ``ticks`` times in a row on ``world``; its last status."""
    leaf = task.make_behavior(token, world)
    status = Status.INVALID
    for _ in range(ticks):
        leaf.initialise() if status != Status.RUNNING else None
        status = leaf.update()
    return status


@pytest.mark.parametrize(("task", "tree"), SOLVED, ids=lambda value: getattr(value, "name", ""))
def test_the_hand_written_tree_completes_every_episode_at_every_level(task, tree) -> None:
    assert evobt.check_task(task) == []
    parsed = read_tree(tree, task.vocabulary)
    for level in task.fault_levels:
        _, completed = make_task_scorer(task, level, 7)([parsed] * 300, range(300))
        assert all(completed), (task.name, level)


@pytest.mark.parametrize("name", ["dishes", "restock", "assembly", "assembly-3", "assembly-9"])
def test_chores_are_found_by_name_and_declare_no_planning_model(name) -> None:
    task = load_task(name)
    assert task.name == name
    assert getattr(task, "planning_model", None) is None


def test_a_look_sets_what_the_robot_saw_and_a_new_cup_does_not_change_it() -> None:
    task = DishesTask()
    world = Kitchen(DishFaults(dishes=1, new_cup=1.0), stream())
    assert tick(task, world, "look_at_counter", 1) == Status.SUCCESS  # a glance: done within its tick
    assert task.conditions["dish_seen?"](world) and not task.conditions["counter_seen_empty?"](world)
    assert tick(task, world, "go_to_counter") == Status.SUCCESS
    assert world.on_counter == 2  # a housemate's cup
    assert tick(task, world, "grasp_dish") == Status.SUCCESS
    assert tick(task, world, "go_to_sink") == Status.SUCCESS and world.on_counter == 2
    world.on_counter = 0
    assert tick(task, world, "look_at_counter", 1) == Status.SUCCESS
    assert task.conditions["counter_seen_empty?"](world)
    world.on_counter = 1
    assert task.conditions["counter_seen_empty?"](world)  # what it saw, not what is true


def test_a_dish_is_rinsed_at_the_sink_and_loaded_clean_only() -> None:
    task = DishesTask()
    world = Kitchen(DishFaults(dishes=1), stream())
    world.robot, world.hand = "dishwasher", "dirty"
    assert tick(task, world, "load_dish", 1) == Status.FAILURE  # refused at once
    assert tick(task, world, "rinse_dish", 1) == Status.FAILURE  # not at the sink
    world.robot = "sink"
    assert tick(task, world, "rinse_dish", 1) == Status.RUNNING
    assert tick(task, world, "rinse_dish") == Status.SUCCESS and world.hand == "clean"
    assert tick(task, world, "rinse_dish", 1) == Status.SUCCESS  # done already
    world.robot = "dishwasher"
    assert tick(task, world, "start_dishwasher", 1) == Status.FAILURE  # the hand is not free
    assert tick(task, world, "load_dish") == Status.SUCCESS and world.loaded == 1 and world.hand is None


def test_starting_the_dishwasher_early_loses_the_dishes_left() -> None:
    task = DishesTask()
    world = Kitchen(DishFaults(dishes=2), stream())
    world.robot = "dishwasher"
    assert tick(task, world, "start_dishwasher") == Status.SUCCESS
    assert world.running and not world.done()
    world.robot, world.hand = "dishwasher", "clean"
    assert tick(task, world, "load_dish", 1) == Status.FAILURE
    outcome = task.outcome(world, ("start_dishwasher",), 2)
    assert not outcome.completed and outcome.fitness == -world.time - 1


def test_a_scan_needs_the_shelf_and_a_report_is_refused_while_a_gap_is_left() -> None:
    task = RestockTask()
    world = Shop(ShopFaults(gaps=1), stream())
    assert tick(task, world, "scan_shelf", 1) == Status.FAILURE and world.seen is None
    for token in ("go_to_shelf", "scan_shelf", "go_to_storeroom", "take_box", "open_box", "go_to_shelf"):
        assert tick(task, world, token) == Status.SUCCESS, token
    assert world.seen is True
    world.robot = "office"
    assert tick(task, world, "report_stocked", 1) == Status.FAILURE  # the gap is left
    world.robot = "shelf"
    assert tick(task, world, "fill_gap") == Status.SUCCESS and world.gaps == 0 and world.box is None
    world.robot = "office"
    assert tick(task, world, "report_stocked") == Status.SUCCESS
    assert task.outcome(world, ("report_stocked",), 2).completed


def test_a_customer_empties_a_filled_slot_on_a_move() -> None:
    world = Shop(ShopFaults(gaps=1, customer=1.0), stream())
    world.go_to("shelf")
    assert world.gaps == 1  # nothing filled yet, nothing to take
    world.filled = 1
    world.go_to("office")
    assert world.gaps == 2


def test_an_operation_needs_the_one_before_and_its_work_stays_true() -> None:
    task = AssemblyTask(5)
    world = Cell(CellFaults(parts=1), task.operations, stream())
    assert task.operations == ("drill", "deburr", "tap")
    assert tick(task, world, "fetch_part") == Status.SUCCESS and world.in_bin == 0
    assert tick(task, world, "deburr_part", 1) == Status.FAILURE  # not drilled yet
    assert tick(task, world, "stow_part", 1) == Status.FAILURE
    for token in ("drill_part", "deburr_part"):
        assert tick(task, world, token) == Status.SUCCESS
    assert task.conditions["drilled?"](world) and task.conditions["deburred?"](world)
    assert not task.conditions["tapped?"](world)
    assert tick(task, world, "ship_crate", 1) == Status.FAILURE  # a part in the fixture
    assert tick(task, world, "tap_part") == Status.SUCCESS
    assert tick(task, world, "stow_part") == Status.SUCCESS and world.stowed == 1
    assert tick(task, world, "ship_crate") == Status.SUCCESS and world.done()


def test_a_part_that_slips_goes_back_to_the_bin_with_its_work_undone() -> None:
    task = AssemblyTask(4)
    world = Cell(CellFaults(parts=1, slip=1.0), task.operations, stream())
    assert tick(task, world, "fetch_part") == Status.SUCCESS
    assert tick(task, world, "drill_part") == Status.FAILURE
    assert (world.in_bin, world.in_fixture, world.stage) == (1, False, 0)


def test_shipping_with_a_part_in_the_bin_loses_it() -> None:
    task = AssemblyTask(3)
    world = Cell(CellFaults(parts=1), task.operations, stream())
    assert tick(task, world, "ship_crate") == Status.SUCCESS
    assert tick(task, world, "fetch_part", 1) == Status.FAILURE
    assert not world.done()


def test_items_are_drawn_from_one_to_three_per_episode() -> None:
    counts = {Kitchen(DishesTask.fault_levels["noisy"], RandomStream.for_episode(3, k)).on_counter for k in range(200)}
    assert counts == {1, 2, 3}
    assert Kitchen(DishesTask.fault_levels["deterministic"], stream()).on_counter == 2


def test_an_assembly_chain_has_three_to_nine_steps_and_pickles_by_its_length() -> None:
    for steps in (2, 10, "6"):
        with pytest.raises(EvobtError, match="3 to 9 steps"):
            AssemblyTask(steps)  # type: ignore[arg-type]
    task = pickle.loads(pickle.dumps(AssemblyTask(8)))
    assert task.steps == 8 and task.name == "assembly-8" and len(task.vocabulary.actions) == 10


def test_a_tree_that_trusts_an_old_look_starts_the_dishwasher_too_early() -> None:
    """A tree that starts the dishwasher on the look it took at the counter, before the walk
    to the dishwasher, leaves the cups a housemate brought meanwhile: that look is what the
    robot saw, not what is true. The hand-written tree looks again on arriving."""
    task = DishesTask()
    trusting = ("f( dishwasher_running? s( counter_seen_empty? f( at_dishwasher? go_to_dishwasher ) start_dishwasher ) "
                "s( f( holding_dish? s( f( at_counter? go_to_counter ) look_at_counter dish_seen? grasp_dish ) ) "
                "f( dish_rinsed? s( f( at_sink? go_to_sink ) rinse_dish ) ) f( at_dishwasher? go_to_dishwasher ) "
                "load_dish ) )")
    def lost(tree: str) -> int:
        count = 0
        for seed in range(300):
            world = Kitchen(DishFaults(dishes=1, new_cup=0.2), RandomStream.for_episode(seed, 0))
            root = build_tree(read_tree(tree, task.vocabulary), lambda token, w=world: task.make_behavior(token, w))
            run_episode(root, task.limits)
            count += not world.done()
        return count

    assert lost(dishes.SOLVED_TREE) == 0
    assert lost(trusting) > 30
