"""Stepping stones: trees kept for what they make happen, the episodes they are watched on,
and how a run starts from them where random trees complete nothing."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from evobt.engine.leaves import CheckedAction, Condition
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome import read_tree
from evobt.gp.config import load_config_file, make_config
from evobt.gp.paper.operators import Operators
from evobt.gp.presets import PRESETS
from evobt.gp.stepping_stones import (
    COUNT_BITS,
    EPISODES,
    STOP_COMPLETED,
    WATCHED_ENGINE,
    WIDE_CAP,
    Archive,
    Played,
    _mixed,
    _Watched,
    _Watcher,
    bucket,
    play_watched,
    stepping_stones,
    watch_action,
    watched_episode,
    watched_scorer,
)
from evobt.learn import learn
from evobt.learn.stones import STONES_MIN_GENERATIONS, stones_floor
from evobt.rng import RandomStream
from evobt.tasks import load_task
from evobt.tasks.chores import AssemblyTask, DishesTask, RestockTask
from evobt.tasks.chores.dishes import SOLVED_TREE as DISHES_TREE
from evobt.tasks.chores.restock import SOLVED_TREE as RESTOCK_TREE
from test_learn_completion import ButtonTask

SHORT = {"episode_budget": 60_000, "stop_min_generations": 0, "select_episodes": 200, "confirm_episodes": 200,
         "polish_check": 2000, "polish_screen": 100, "tidy_episodes": 1000, "final_episodes": 200, "workers": 1}
"""The default preset cut short, for a run that takes seconds."""


def test_buckets_count_a_thing_done_again_ever_more_coarsely() -> None:
    assert [bucket(count) for count in (0, 1, 2, 3, 4, 7, 8, 50)] == [0, 1, 2, 2, 3, 3, 4, 4]


def test_watching_counts_each_condition_turning_true_and_false_and_changes_nothing() -> None:
    task = AssemblyTask(3)
    tree = read_tree(task.solved_tree, task.vocabulary)
    played = play_watched(task, "deterministic", tree, seed=5)
    values, completed = make_task_scorer(task, "deterministic", 5)([tree] * EPISODES, range(EPISODES))
    assert played.completed == sum(completed) == EPISODES
    assert math.isclose(played.fitness, math.fsum(values) / EPISODES)
    # each episode: two parts fetched, drilled and stowed; one check that saw a part first
    # and one that saw the bin empty; one shipping
    conditions = task.vocabulary.conditions
    events = dict(zip([(name, turn) for name in conditions for turn in ("false", "true")], played.cell(), strict=True))
    twice, once = bucket(2 * EPISODES), bucket(EPISODES)
    assert events[("part_in_fixture?", "true")] == events[("part_in_fixture?", "false")] == twice
    assert events[("drilled?", "true")] == twice
    assert events[("part_seen?", "true")] == events[("bin_seen_empty?", "true")] == once
    assert events[("shipped?", "true")] == once and events[("shipped?", "false")] == 0


def test_a_cell_keeps_its_fittest_tree_and_the_shorter_of_equals() -> None:
    archive = Archive({})
    cell = (1, 0)
    assert archive.offer(Played(("a",), -3.0, 0, cell))
    assert not archive.offer(Played(("b",), -4.0, 0, cell))
    assert archive.offer(Played(("s(", "a", "b", ")"), -2.0, 0, cell))
    assert not archive.offer(Played(("s(", "a", "c", ")"), -2.0, 0, cell))
    assert archive.offer(Played(("c",), -2.0, 0, cell))
    assert archive.offer(Played(("d",), -9.0, 1, (2, 0)))
    assert archive.best(2) == [("d",), ("c",)]  # completing comes first
    assert archive.fittest().tree == ("c",) and archive.fittest_completing_nothing() == -2.0


def test_the_wide_archive_tells_apart_trees_that_the_capped_one_puts_in_one_cell() -> None:
    once, thrice = Played(("a",), 1.0, 0, (8, 0)), Played(("b",), 0.0, 0, (24, 0))
    assert once.cell() == thrice.cell() and once.cell(WIDE_CAP) != thrice.cell(WIDE_CAP)
    capped, wide = Archive({}), Archive({}, WIDE_CAP)
    for played in (once, thrice):
        capped.offer(played)
        wide.offer(played)
    assert len(capped.elites) == 1 and len(wide.elites) == 2


def test_where_no_search_found_the_way_the_trees_handed_on_take_turns_from_each_archive() -> None:
    first, second = Archive({}), Archive({})
    for index, archive in enumerate((first, second)):
        for rank, count in enumerate((1, 2, 4), start=1):  # three cells
            archive.offer(Played((f"t{index}{rank}",), float(rank), 0, (count, 0)))
    second.offer(Played(("t03",), 3.0, 0, (9, 9)))  # a tree both found
    assert _mixed([first, second], 5) == [("t03",), ("t02",), ("t13",), ("t01",), ("t12",)]


def test_two_searches_side_by_side_find_a_completing_tree_and_repeat() -> None:
    task = AssemblyTask(3)
    vocabulary = task.vocabulary
    found = [stepping_stones(task, "noisy", vocabulary.conditions, vocabulary.actions, seed=3, budget=200_000,
                             hand_on=10, initial_length=4, archives=2) for _ in range(2)]
    assert found[0] is not None and found[0] == found[1]
    assert found[0].completes >= STOP_COMPLETED and found[0].episodes < 200_000 and found[0].found_by in (0, 1)
    single = stepping_stones(task, "noisy", vocabulary.conditions, vocabulary.actions, seed=3, budget=200_000,
                             hand_on=10, initial_length=4)
    assert single is not None and found[0].cells > single.cells  # two archives held


def test_the_number_of_archives_is_checked_and_recorded_only_where_it_counts() -> None:
    for wrong in (0, 17):
        with pytest.raises(EvobtError, match="stepping_stones_archives must be from 1 to 16"):
            make_config({"stepping_stones_archives": wrong})
    assert make_config({}).to_dict()["stepping_stones_archives"] == 2
    assert "stepping_stones_archives" not in make_config({"stepping_stones_archives": 1}).to_dict()
    assert "stepping_stones_archives" not in make_config({"preset": "racing", "stepping_stones_archives": 3}).to_dict()


def test_the_search_finds_a_tree_that_completes_where_random_trees_never_do_and_repeats() -> None:
    task = AssemblyTask(3)
    vocabulary = task.vocabulary
    found = [stepping_stones(task, "noisy", vocabulary.conditions, vocabulary.actions, seed=3, budget=200_000,
                             hand_on=10, initial_length=4) for _ in range(2)]
    assert found[0] is not None and found[0] == found[1]
    assert found[0].completes >= STOP_COMPLETED and len(found[0].trees) == 10
    assert found[0].episodes < 200_000
    best = found[0].trees[0]
    assert play_watched(task, "noisy", best, seed=123, episodes=40).completed > 0


def test_where_a_random_tree_completes_no_stepping_stones_are_searched() -> None:
    task = ButtonTask()
    assert stepping_stones(task, "deterministic", ("pressed?",), ("press", "wait"), seed=1, budget=10_000,
                           hand_on=5, initial_length=4) is None


def test_only_the_default_searches_for_stepping_stones_and_old_configurations_read_as_before() -> None:
    assert PRESETS["default"]["stepping_stones"] > 0
    assert all("stepping_stones" not in values for name, values in PRESETS.items() if name != "default")
    assert "stepping_stones" not in make_config({"preset": "racing"}).to_dict()


def test_a_default_run_starts_from_stepping_stones_and_records_them(tmp_path: Path) -> None:
    config = make_config({"task": "assembly-3", "seed": 2, **SHORT})
    result = learn(config, tmp_path / "run", quiet=True)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    stones = meta["stepping_stones"]
    assert stones["fittest_completes"] >= STOP_COMPLETED and stones["episodes"] > 0
    assert stones["archives"] == 2 and stones["found_by"] in (0, 1)  # a search passed the stopping rule
    assert meta["wall_s"] >= stones["wall_s"] > 0  # the run's wall time counts its stepping stones
    recorded = load_config_file(tmp_path / "run" / "config.toml")
    assert len(recorded["initial_trees"]) == stones["trees"]
    assert recorded["race_paired"] is True and "stop_min_generations" not in recorded  # SHORT's 0, kept
    final = json.loads((tmp_path / "run" / "final.json").read_text())
    assert final["success_rate"] > 0.5 and "warnings" not in meta
    # the recorded configuration repeats the run without searching again
    again = learn(make_config(recorded), tmp_path / "again", quiet=True)
    assert "stepping_stones" not in json.loads((tmp_path / "again" / "meta.json").read_text())
    assert again.best_text == result.best_text


def test_a_task_with_a_planning_model_starts_from_its_plan_not_from_stepping_stones(tmp_path: Path) -> None:
    config = make_config({"task": "courier", "seed": 1, **SHORT})
    assert config.initial_trees  # the plan
    learn(config, tmp_path / "run", quiet=True)
    assert "stepping_stones" not in json.loads((tmp_path / "run" / "meta.json").read_text())
    assert load_task("courier").planning_model is not None


def test_an_episodes_record_caps_each_count_at_eight_and_buckets_as_the_counts_would() -> None:
    task = AssemblyTask(3)
    tree = read_tree(task.solved_tree, task.vocabulary)
    fitness, records = watched_scorer(task, "deterministic", 5)([tree, ("fetch_part",)], [0, 0])
    assert records[0] & 1 and not records[1] & 1  # bit 0: completed
    counts = [(records[0] >> (1 + COUNT_BITS * index)) & 15 for index in range(2 * len(task.vocabulary.conditions))]
    assert max(counts) <= 8 and sum(counts) > 0
    assert fitness[0] == make_task_scorer(task, "deterministic", 5)([tree], [0])[0][0]
    # a tree that repeats a thing more than eight times in one episode buckets as "8 or more"
    assert bucket(sum([8, 1])) == bucket(sum([50, 1])) == 4


class _Forwarding:
    """An action of a class the watcher does not know, so it wraps it and looks after every tick that ends it."""

    __slots__ = ("inner",)

    def __init__(self, inner: Behavior) -> None:
        self.inner = inner

    def initialise(self) -> None:
        self.inner.initialise()

    def update(self) -> Status:
        return self.inner.update()


@pytest.mark.parametrize(("task", "solved"), [(DishesTask(), DISHES_TREE), (RestockTask(), RESTOCK_TREE),
                                             (AssemblyTask(4), AssemblyTask(4).solved_tree)],
                         ids=["dishes", "restock", "assembly-4"])
def test_looking_only_after_an_action_acts_sees_what_looking_after_every_tick_sees(task: Any, solved: str) -> None:
    vocabulary = task.vocabulary
    operators = Operators(vocabulary.conditions, vocabulary.actions, RandomStream(11))
    trees = [operators.random_tree(1 + size % 30) for size in range(300)]
    trees.append(read_tree(solved, vocabulary))
    episodes = [tree_index % 7 for tree_index in range(len(trees))]
    quick, wrapped = ([watched_episode(task, "noisy", tree, RandomStream.for_episode(9, episode), every_tick=every)
                       for tree, episode in zip(trees, episodes, strict=True)] for every in (False, True))
    assert quick == wrapped
    assert len({record for _, record in quick}) > 10  # the trees did many different things
    assert isinstance(watch_action(CheckedAction(bool, bool, bool), _Watcher([])), CheckedAction)
    assert isinstance(watch_action(_Forwarding(Condition(bool)), _Watcher([])), _Watched)


def test_watched_episodes_are_refused_for_a_task_that_plays_no_episodes_of_its_own() -> None:
    with pytest.raises(EvobtError, match="cannot be watched"):
        make_task_scorer(load_task("pickplace"), "deterministic", 1, WATCHED_ENGINE)


def test_the_stepping_stones_are_the_same_on_two_workers_as_in_one_process(tmp_path: Path) -> None:
    trees, sent = [], []
    for workers in (1, 2):
        config = make_config({"task": "assembly-3", "seed": 4, **SHORT, "episode_budget": 2000, "workers": workers})
        learn(config, tmp_path / str(workers), quiet=True)
        trees.append(load_config_file(tmp_path / str(workers) / "config.toml")["initial_trees"])
        sent.append(json.loads((tmp_path / str(workers) / "meta.json").read_text())["stepping_stones"][
            "batches_on_workers"])
    assert trees[0] == trees[1] and len(trees[0]) > 1
    assert sent[0] == 0 < sent[1]


def test_a_run_from_stepping_stones_lowers_the_presets_floor_but_keeps_one_set_by_hand() -> None:
    assert stones_floor(make_config({"task": "dishes"})) == STONES_MIN_GENERATIONS < PRESETS["default"][
        "stop_min_generations"]
    assert stones_floor(make_config({"task": "dishes", "stop_min_generations": 2000})) == 2000
