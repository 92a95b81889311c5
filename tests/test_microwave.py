"""The microwave task: its starts, transitions, leaves and declarations, and that a tree
for the tidy start is stuck where the plate is in the way or the mug on the floor while
its robust example is not."""

from __future__ import annotations

import itertools
from collections import Counter

import pytest

import evobt
from evobt.engine import Status, build_tree, run_episode
from evobt.genome import read_tree, rule_violations
from evobt.rng import RandomStream
from evobt.tasks import load_task
from evobt.tasks.check import examine_task
from evobt.tasks.microwave import FAULT_LEVELS, SOLVED_TREE, MicrowaveTask
from evobt.tasks.microwave.world import COUNTER, CUPBOARD, FLOOR, HAND, MICROWAVE, REFUSED_TIME, Kitchen, KitchenFaults

TASK = MicrowaveTask()
TIDY_TREE = ("s( f( mug_in_microwave? s( f( holding_mug? pick_mug ) f( door_open? open_door ) put_mug_in ) ) "
             "f( door_closed? close_door ) )")
"""What a tree for the tidy start looks like: pick the mug, open the door, put it in, close."""

STARTS = [dict(zip(("mug", "plate", "door_open"), start, strict=True))
          for start in itertools.product((COUNTER, FLOOR), (CUPBOARD, MICROWAVE, HAND), (False, True))]


def kitchen(start: dict | None = None, seed: int = 0, **faults: float) -> Kitchen:
    world = Kitchen(KitchenFaults(**faults), RandomStream.for_episode(seed, 0))
    for name, value in (start or {}).items():
        setattr(world, name, value)
    return world


def completes(tree: str, start: dict) -> bool:
    """Whether ``tree`` finishes the task from this start, without faults."""
    world = kitchen(start)
    root = build_tree(read_tree(tree, TASK.vocabulary), lambda token: TASK.make_behavior(token, world))
    run_episode(root, TASK.limits)
    return world.task_done()


# ----- starts and transitions -----


def test_the_tidy_start_draws_nothing() -> None:
    world = Kitchen(FAULT_LEVELS["deterministic"], RandomStream.for_episode(4, 0))
    assert (world.mug, world.plate, world.door_open) == (COUNTER, CUPBOARD, False)
    assert world.stream.state == RandomStream.for_episode(4, 0).state


def test_an_untidy_start_is_three_draws_and_often_not_the_tidy_one() -> None:
    layouts: Counter = Counter()
    for seed in range(4000):
        world = Kitchen(FAULT_LEVELS["untidy"], RandomStream.for_episode(seed, 0))
        stream = RandomStream.for_episode(seed, 0)
        for _ in range(3):
            stream.next_u64()
        assert world.stream.state == stream.state
        layouts[world.mug, world.plate] += 1
    assert set(layouts) == set(itertools.product((COUNTER, FLOOR), (CUPBOARD, MICROWAVE, HAND)))
    assert 0.32 < layouts[COUNTER, CUPBOARD] / 4000 < 0.38  # 0.7 * 0.5


def test_a_refused_transition_takes_time_and_draws_nothing() -> None:
    world = kitchen(grasp_fail=1.0, slip=1.0)
    state = world.stream.state
    assert not world.put_mug_in() and not world.take_plate() and not world.stow_plate()
    assert not world.move_door(False) and not world.grasp_mug(FLOOR)
    assert world.time == 5 * REFUSED_TIME and world.stream.state == state


def test_grasps_fail_and_the_mug_slips_to_the_floor() -> None:
    world = kitchen(grasp_fail=1.0)
    assert not world.grasp_mug(COUNTER) and world.mug == COUNTER
    world = kitchen({"door_open": True}, slip=1.0)
    assert world.grasp_mug(COUNTER) and not world.put_mug_in() and world.mug == FLOOR
    assert world.grasp_mug(FLOOR) and world.mug == HAND


def test_the_microwave_and_the_hand_hold_one_thing() -> None:
    world = kitchen({"plate": MICROWAVE, "door_open": True})
    assert world.grasp_mug(COUNTER) and not world.put_mug_in() and not world.take_plate()
    world = kitchen({"plate": HAND})
    assert not world.grasp_mug(COUNTER) and world.stow_plate() and world.grasp_mug(COUNTER)


def test_an_action_leaf_is_done_at_once_refused_at_once_or_takes_two_ticks() -> None:
    world = kitchen()
    leaf = TASK.make_behavior("close_door", world)
    leaf.initialise()
    assert leaf.update() == Status.SUCCESS and world.time == 0  # closed already
    leaf = TASK.make_behavior("put_mug_in", world)
    leaf.initialise()
    assert leaf.update() == Status.FAILURE and world.time == REFUSED_TIME
    leaf = TASK.make_behavior("pick_mug", world)
    leaf.initialise()
    assert leaf.update() == Status.RUNNING and world.mug == COUNTER
    assert leaf.update() == Status.SUCCESS and world.mug == HAND
    leaf.initialise()
    assert leaf.update() == Status.SUCCESS  # holding it already


# ----- declarations -----


def _conditions(world: Kitchen) -> dict[str, bool]:
    return {name: TASK.make_behavior(name, world).update() == Status.SUCCESS for name in TASK.vocabulary.conditions}


def test_the_declarations_say_every_effect_of_every_action_in_every_state() -> None:
    """In every state, each action that acts has exactly one rule whose needs hold, and it
    predicts every condition after; an action refused or done already has none."""
    model = TASK.planning_model
    used = set()
    states = [{"mug": mug, "plate": plate, "door_open": door}
              for mug, plate, door in itertools.product((COUNTER, FLOOR, HAND, MICROWAVE), (CUPBOARD, MICROWAVE, HAND),
                                                        (False, True))
              if not (mug == plate == HAND or mug == plate == MICROWAVE)]
    assert len(states) == 20
    for start, action in itertools.product(states, TASK.vocabulary.actions):
        world = kitchen(start)
        before = _conditions(world)
        leaf = TASK.make_behavior(action, world)
        leaf.initialise()
        acts = leaf.update() == Status.RUNNING
        applying = [number for number, rule in enumerate(model.rules)
                    if rule.action == action and all(before[name] for name in rule.needs)]
        used.update(applying)
        if not acts:
            assert not applying, (action, start)
            continue
        assert leaf.update() == Status.SUCCESS and len(applying) == 1, (action, start)
        rule = model.rules[applying[0]]
        predicted = {**before, **dict.fromkeys(rule.makes_true, True), **dict.fromkeys(rule.makes_false, False)}
        assert _conditions(world) == predicted, (action, start)
    assert used == set(range(len(model.rules)))


def test_the_registry_knows_the_task_and_the_checker_notes_what_only_the_world_makes_true() -> None:
    task = load_task("microwave")
    assert isinstance(task, MicrowaveTask) and task.default_faults == "noisy" and task.default_pool == "necessary"
    assert [level for level in task.fault_levels if task.noise_free(level)] == ["deterministic"]
    assert set(task.pools["necessary"].leaves) < set(task.pools["planning"].leaves)
    found = examine_task(task)
    assert found.problems == [] and evobt.check_task(task) == []
    assert task.planning_model.world_made() == ("mug_on_counter?", "mug_on_floor?", "plate_in_microwave?")
    assert len(found.notes) == 3


# ----- the robust example and a tree for the tidy start -----


def test_a_tree_for_the_tidy_start_is_stuck_where_the_plate_is_in_the_way_or_the_mug_on_the_floor() -> None:
    stuck = [start for start in STARTS if not completes(TIDY_TREE, start)]
    assert stuck == [start for start in STARTS if start["mug"] == FLOOR or start["plate"] != CUPBOARD]


def test_the_robust_example_completes_every_start() -> None:
    assert rule_violations(read_tree(SOLVED_TREE, TASK.vocabulary), TASK.vocabulary,
                           TASK.pools["necessary"].leaves) == []
    assert all(completes(SOLVED_TREE, start) for start in STARTS)


@pytest.mark.parametrize(("level", "robust", "tidy"), [
    ("deterministic", (1.0, 1.0), (1.0, 1.0)),
    ("untidy", (1.0, 1.0), (0.3, 0.4)),
    ("noisy", (0.99, 1.0), (0.28, 0.38)),
    ("hard", (0.96, 0.99), (0.24, 0.34)),
])
def test_the_robust_example_and_the_tidy_tree_on_every_level(level: str, robust: tuple, tidy: tuple) -> None:
    for tree, (low, high) in ((SOLVED_TREE, robust), (TIDY_TREE, tidy)):
        result = evobt.evaluate(tree, task=TASK, faults=level, episodes=1000, seed=3)
        assert low <= result.completed_fraction <= high, (tree, level, result.completed_fraction)


def test_the_threshold_lies_between_an_unfinished_task_and_the_robust_tree() -> None:
    robust = evobt.evaluate(SOLVED_TREE, task=TASK, faults="noisy", episodes=200)
    assert 100 < TASK.fitness_threshold < robust.fitness_mean
