"""Paired races: a tree's first episodes read through a reference tree's on the same ones."""

from __future__ import annotations

from collections.abc import Sequence

import pytest

from evobt.gp.cache import FitnessCache
from evobt.gp.config import make_config
from evobt.gp.racing.islands import Archipelago, Island
from evobt.gp.racing.pairing import Baseline
from evobt.gp.racing.races import Races

EASY = 5
"""Episodes 0 to 4 of the scorer below are easy ones: every tree gets 10 more on them."""


def score(trees: Sequence[tuple[str, ...]], episodes: Sequence[int]) -> tuple[list[float], list[bool]]:
    """A tree's quality is its length; the first episodes are easy for every tree."""
    return [float(len(tree)) + (10.0 if episode < EASY else 0.0) for tree, episode in
            zip(trees, episodes, strict=True)], [True] * len(trees)


def test_a_baseline_tells_how_much_easier_the_first_episodes_were() -> None:
    baseline = Baseline(("t",), [10.0, 0.0, 0.0, 2.0])
    assert baseline.offset(1) == pytest.approx(7.0)
    assert baseline.offset(2) == pytest.approx(2.0)
    assert baseline.offset(3) == pytest.approx(10 / 3 - 3)
    assert baseline.offset(4) == baseline.offset(100) == pytest.approx(0.0)
    assert Baseline.from_dict(baseline.to_dict()) == baseline and Baseline.from_dict(None) is None


def test_episode_values_are_the_scorers_and_bring_the_entry_up_to_them() -> None:
    cache = FitnessCache(score, reevaluate=False)
    tree = ("a", "b")
    cache.request_up_to([tree], 3)
    cache.resolve()
    values = cache.episode_values(tree, 8)
    assert values == [12.0] * EASY + [2.0] * 3
    assert cache.counts[tree] == 8 and cache.fitness(tree) == pytest.approx(sum(values) / 8)
    assert cache.episodes == 3 + 8


def races_with(paired: bool) -> tuple[Races, FitnessCache, tuple[str, ...], tuple[str, ...]]:
    races = Races(make_config({"faults": "stoch3", "race_paired": paired, "race_max": 40}))
    cache = FitnessCache(score, reevaluate=False)
    member, newcomer = ("x", "y", "z"), ("p", "q", "r")  # equally good
    cache.request_up_to([member], 40)
    cache.request_up_to([newcomer], EASY)
    cache.resolve()
    world = Archipelago([Island([member, newcomer], [], 0.0, 0)], [member], 0)
    races.follow_leader(world, cache)
    return races, cache, member, newcomer


def test_unpaired_a_newcomer_on_the_easy_first_episodes_looks_better_than_an_equal_member() -> None:
    races, cache, member, newcomer = races_with(paired=False)
    assert races.baseline is None
    member_mean, newcomer_mean = races.means([member, newcomer], cache)
    assert newcomer_mean == member_mean + 10.0 * (1 - EASY / 40)


def test_paired_an_equal_newcomer_is_judged_equal_and_the_leader_has_run_the_whole_race() -> None:
    races, cache, member, newcomer = races_with(paired=True)
    assert races.baseline is not None and races.baseline.tree == member
    member_mean, newcomer_mean = races.means([member, newcomer], cache)
    assert newcomer_mean == pytest.approx(member_mean)
    assert races.means([member], cache) == cache.fitness_of([member])  # a whole race is read as it is
    assert cache.counts[member] == 40


def test_races_are_paired_only_where_actions_can_fail() -> None:
    assert not Races(make_config({"faults": "deterministic", "race_paired": True})).paired
    assert "race_paired" not in make_config({"preset": "racing"}).to_dict()


def test_a_correction_only_lowers_a_mean_so_hard_first_episodes_lift_no_one() -> None:
    def hard_start(trees: Sequence[tuple[str, ...]], episodes: Sequence[int]) -> tuple[list[float], list[bool]]:
        values = [float(len(tree)) - (10.0 if episode < EASY and len(tree) > 1 else 0.0)
                  for tree, episode in zip(trees, episodes, strict=True)]
        return values, [True] * len(trees)

    races = Races(make_config({"faults": "stoch3", "race_paired": True, "race_max": 40}))
    cache = FitnessCache(hard_start, reevaluate=False)
    member, idle = ("x", "y", "z"), ("i",)  # the idle tree meets every episode alike
    cache.request_up_to([member], 40)
    cache.request_up_to([idle], EASY)
    cache.resolve()
    races.follow_leader(Archipelago([Island([member, idle], [], 0.0, 0)], [member], 0), cache)
    assert races.baseline is not None and races.baseline.offset(EASY) < 0
    assert races.means([idle], cache) == cache.fitness_of([idle])


def test_before_any_tree_settles_the_reference_is_generation_0s_best() -> None:
    races = Races(make_config({"faults": "stoch3", "race_paired": True, "race_max": 40}))
    cache = FitnessCache(score, reevaluate=False)
    best, other = ("a", "b", "c", "d"), ("e",)
    cache.request_up_to([best, other], EASY)
    cache.resolve()
    world = Archipelago([Island([other, best], [], 0.0, 0)], [], 0)  # no hall yet
    races.follow_leader(world, cache)
    assert races.baseline is not None and races.baseline.tree == best and cache.counts[best] == 40
    spent = cache.episodes
    races.follow_leader(world, cache)  # kept until a hall leader takes over: no episodes spent again
    assert cache.episodes == spent
