"""The racing search and its parts: races for episodes, grafts, removals, restarts, the final choice."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import pytest

from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.tokens import Tree, tree_length
from evobt.gp.cache import FitnessCache
from evobt.gp.config import make_config
from evobt.gp.paper.variation import make_operators
from evobt.gp.racing.grafting import graft
from evobt.gp.racing.islands import Archipelago, Island, migrate
from evobt.gp.racing.search import RacingSearch
from evobt.gp.racing.simplify import removals
from evobt.gp.search import SearchState
from evobt.gp.searches import make_search
from evobt.gp.structure import StructureChecker
from evobt.learn import learn
from evobt.rng import RandomStream

FIG1_TEXT = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
FIG1: Tree = tuple(FIG1_TEXT.split())
QUICK = {"generations": 60, "islands": 2, "select_episodes": 200, "confirm_episodes": 300, "final_episodes": 300,
         "tidy_episodes": 300}


def search_for(values: dict[str, object]) -> RacingSearch:
    config = make_config({**QUICK, **values})
    task = config.load_task()
    vocabulary = task.pools[config.pool].vocabulary
    scorer = make_task_scorer(task, config.faults, config.seed)
    search = make_search(config, vocabulary.conditions, vocabulary.actions, scorer)
    assert isinstance(search, RacingSearch)
    return search


def evolve(search: RacingSearch) -> SearchState:
    state = search.start(time.monotonic)
    while not search.finished(state):
        search.step(state, time.monotonic)
    return state


def recording_scorer(calls: list[tuple[Tree, int]]):
    def score(genomes, episodes):
        calls.extend(zip(genomes, episodes, strict=True))
        return [float(-len(genome) - episode) for genome, episode in zip(genomes, episodes, strict=True)], [
            False
        ] * len(genomes)

    return score


def test_the_default_preset_is_the_racing_search_and_the_paper_presets_stay_the_paper_gp() -> None:
    assert make_config({}).search == "racing" and make_config({}).preset == "default"
    assert make_config({"preset": "plan-racing"}).search == "racing"
    assert make_config({"preset": "racing"}).search == "racing"
    assert make_config({"preset": "paper"}).search == "paper-gp"
    assert make_config({"preset": "authors-code"}).search == "paper-gp"
    assert make_config({"preset": "paper"}).generations == 8000


def test_a_race_brings_each_genome_to_the_same_episodes() -> None:
    calls: list[tuple[Tree, int]] = []
    cache = FitnessCache(recording_scorer(calls), reevaluate=False)
    first, second = ("localise",), ("pick",)
    cache.request_up_to([first, second], 3)
    cache.resolve()
    cache.request_up_to([first], 5)
    cache.request_up_to([second], 2)  # already has more: nothing to do
    cache.resolve()
    assert calls == [(first, 0), (first, 1), (first, 2), (second, 0), (second, 1), (second, 2), (first, 3), (first, 4)]
    assert cache.counts == {first: 5, second: 3}
    assert cache.fitness(first) == pytest.approx(-1 - (0 + 1 + 2 + 3 + 4) / 5)
    low, high = cache.interval(first)
    assert low < cache.fitness(first) < high


def test_removals_drop_one_node_each_way() -> None:
    tree = tuple(["s(", "a", "f(", "b?", "c", ")", "d", ")"])
    found = set(removals(tree))
    assert tuple(["s(", "f(", "b?", "c", ")", "d", ")"]) in found  # a leaf
    assert tuple(["s(", "a", "b?", "c", "d", ")"]) in found  # a control node dissolved
    assert tuple(["s(", "a", "d", ")"]) in found  # a whole subtree
    assert tree not in found
    dropped = tuple(["s(", "a", "d", ")"])
    assert all(tree_length(option) == tree_length(tree) - 1 or option == dropped for option in found)


def test_grafts_add_a_small_valid_subtree() -> None:
    config = make_config({})
    task = config.load_task()
    vocabulary = task.pools[config.pool].vocabulary
    ops = make_operators(config, vocabulary.conditions, vocabulary.actions, RandomStream(11))
    checker = StructureChecker(vocabulary.conditions, vocabulary.actions)
    made = 0
    for _ in range(2000):
        child = graft(ops, FIG1)
        if child is None:
            continue
        made += 1
        assert checker.is_valid(child)
        assert 3 <= tree_length(child) - tree_length(FIG1) <= 5
    assert made > 1000


def test_the_reported_tree_is_confirmed_on_unseen_episodes_and_fresh_episodes_agree(tmp_path: Path) -> None:
    for faults in ("deterministic", "stoch1", "stoch3", "stoch4", "safety"):
        folder = tmp_path / faults
        learn(make_config({**QUICK, "faults": faults, "seed": 5}), folder, quiet=True)
        best = json.loads((folder / "best.json").read_text())
        final = json.loads((folder / "final.json").read_text())
        low, high = best["fitness_ci95"]
        assert low <= best["fitness"] <= high and best["evaluations"] == QUICK["confirm_episodes"]
        # two independent estimates of one tree's mean: within four joint standard errors
        assert best["text"] == final["text"]
        joint = math.hypot((high - low) / 3.92, 0.0) * math.sqrt(1 + QUICK["confirm_episodes"] / final["episodes"])
        assert abs(best["fitness"] - final["fitness_mean"]) <= 4 * joint + 1e-9, faults
        assert best["final_choice"]["length"] <= best["final_choice"]["selected_length"]


def test_simplification_removes_a_node_that_never_changes_the_outcome() -> None:
    search = search_for({"preset": "plan-racing", "faults": "deterministic"})
    padded = FIG1[:2] + ("cube0_placed?",) + FIG1[2:]  # in scenario 1 the same test as task_done?, checked again
    cache = FitnessCache(search.scorer, reevaluate=False)
    cache.request_up_to([padded], 1)
    cache.resolve()
    island = Island([padded], [cache.fitness(padded)], cache.fitness(padded), 0)
    world = Archipelago([island], [padded], 0)
    state = SearchState(0, RandomStream(1), cache, [], padded, cache.fitness(padded), world)
    conclusion = search.conclude(state)
    assert tree_length(conclusion.tree) < tree_length(padded)
    assert conclusion.stages["simplified_fitness"] >= conclusion.stages["selected_fitness"] + 0.5 - 1e-9


def test_stagnant_islands_restart_but_never_the_leading_one(monkeypatch: pytest.MonkeyPatch) -> None:
    search = search_for({"faults": "deterministic", "restart_after": 5, "islands": 3, "generations": 80})
    state = search.start(time.monotonic)
    restarted: list[tuple[float, float]] = []
    restart = search._restart

    def recorded(island: Island, *args: object) -> None:
        others = [other.best for other in state.extra.islands if other is not island]
        restarted.append((island.best, max(others)))
        restart(island, *args)

    monkeypatch.setattr(search, "_restart", recorded)
    while not search.finished(state):
        search.step(state, time.monotonic)
    assert restarted and state.extra.restarts == len(restarted)
    assert all(best <= best_elsewhere for best, best_elsewhere in restarted)


def test_the_same_seed_gives_the_same_run_and_another_seed_another() -> None:
    first = evolve(search_for({"faults": "stoch3", "seed": 2, "generations": 30}))
    again = evolve(search_for({"faults": "stoch3", "seed": 2, "generations": 30}))
    other = evolve(search_for({"faults": "stoch3", "seed": 3, "generations": 30}))
    assert first.records == again.records and first.extra == again.extra
    assert first.records != other.records


def test_target_fitness_stops_the_run_and_meta_says_why(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    settings = {**QUICK, "preset": "racing", "faults": "deterministic", "generations": 5000, "target_fitness": -700.0}
    result = learn(make_config(settings), folder, quiet=True)
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["stop_reason"] == "target fitness reached" and meta["search"] == "racing"
    assert result.generations < 4999
    rows = (folder / "log.csv").read_text().splitlines()
    assert float(rows[-1].split(",")[2]) >= -700.0 > float(rows[-2].split(",")[2])


def test_migration_sends_each_islands_best_to_the_worst_place_of_the_next_island() -> None:
    trees = [(f"move_rand_{k}",) for k in range(1, 10)]
    islands = [
        Island(trees[3 * k : 3 * k + 3], [-10.0 * k - 1, -10.0 * k - 2, -10.0 * k - 3], -1.0, 0) for k in range(3)
    ]
    migrate(Archipelago(islands, [], 0))
    assert islands[1].trees == [trees[3], trees[4], trees[0]] and islands[1].fitness[2] == -1.0
    assert islands[2].trees == [trees[6], trees[7], trees[3]]
    assert islands[0].trees == [trees[0], trees[1], trees[6]]


def test_the_stopping_record_is_beaten_only_beyond_its_interval_and_stands_by_episodes_and_generations() -> None:
    from evobt.gp.racing.stopping import Record

    record = Record()
    assert not record.stalled(10**9, 10**6, patience=1.0, min_generations=0)  # no record yet
    record.offer(-20.0, 0.5, episodes=1000, generation=10)
    assert (record.mean, record.episodes, record.generation) == (-20.0, 1000, 10)
    record.offer(-19.6, 0.1, episodes=1500, generation=12)  # within the half width: noise
    record.offer(-20.0 + 0.19, 0.0, episodes=1600, generation=13)  # within 1 % as well
    assert record.episodes == 1000
    record.offer(-19.4, 0.2, episodes=2000, generation=20)
    assert (record.mean, record.half_width, record.episodes) == (-19.4, 0.2, 2000)
    assert not record.stalled(3999, 100, patience=1.0, min_generations=5)  # not twice the episodes yet
    assert not record.stalled(4000, 24, patience=1.0, min_generations=5)  # not 5 generations yet
    assert record.stalled(4000, 25, patience=1.0, min_generations=5)
    assert not record.stalled(4000, 25, patience=0.0, min_generations=5)  # patience 0: never
    assert Record.from_dict(record.to_dict()) == record and Record.from_dict(None) == Record()


def test_a_run_stops_when_its_best_tree_has_settled_and_says_so(tmp_path: Path) -> None:
    values = {"faults": "stoch3", "generations": 3000, "seed": 2, "stop_min_generations": 30, "race_max": 50,
              "islands": 2, "select_episodes": 50, "confirm_episodes": 50, "final_episodes": 10,
              "tidy_episodes": 100, "polish_check": 200, "polish_screen": 20}
    learn(make_config(values), tmp_path / "run", quiet=True)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    rows = (tmp_path / "run" / "log.csv").read_text().splitlines()[1:]
    assert meta["stop_reason"] == "best tree settled" and 30 < len(rows) < 3000
    learn(make_config({**values, "stop_patience": 0.0, "generations": len(rows) + 20}), tmp_path / "on", quiet=True)
    assert json.loads((tmp_path / "on" / "meta.json").read_text())["stop_reason"] == "generations done"


def test_where_nothing_fails_the_stopping_rule_waits_for_the_generations(tmp_path: Path) -> None:
    """A tree costs one episode there and the last gains come late, so the rule does not apply."""
    values = {"faults": "deterministic", "generations": 400, "seed": 2, "stop_min_generations": 30,
              "select_episodes": 1, "confirm_episodes": 1, "final_episodes": 10}
    learn(make_config(values), tmp_path / "run", quiet=True)
    assert json.loads((tmp_path / "run" / "meta.json").read_text())["stop_reason"] == "generations done"
