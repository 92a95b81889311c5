"""Polishing: the trees one edit away, and the local search that walks them."""

from __future__ import annotations

import json
import zlib
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.tokens import Tree
from evobt.gp.config import DEFAULT_PRESET, POLISH_FIELDS, make_config
from evobt.gp.racing.neighbours import (
    guarded_branches,
    insertions,
    moves,
    neighbours,
    relocations,
    replacements,
    swaps,
)
from evobt.gp.racing.polish import paired_gain, polish
from evobt.gp.structure import StructureChecker
from evobt.learn import learn


def tokens(text: str) -> Tree:
    return tuple(text.split())


FIG1 = tokens("f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )")
SMALL = tokens("s( tuck f( a? pick ) )")
LEAVES = ("a?", "tuck", "pick")


def test_replacements_change_one_leaf_to_another_of_the_pool() -> None:
    found = replacements(SMALL, LEAVES)
    assert tokens("s( pick f( a? pick ) )") in found and tokens("s( tuck f( tuck pick ) )") in found
    assert SMALL not in found and len(found) == 3 * 2


def test_insertions_put_a_leaf_at_every_child_slot() -> None:
    found = set(insertions(SMALL, LEAVES))
    for text in ("s( a? tuck f( a? pick ) )", "s( tuck pick f( a? pick ) )", "s( tuck f( a? pick ) tuck )",
                 "s( tuck f( pick a? pick ) )", "s( tuck f( a? tuck pick ) )", "s( tuck f( a? pick a? ) )"):
        assert tokens(text) in found, text
    assert len(found) == 15  # six slots times three leaves, less the three pairs that repeat a leaf


def test_moves_carry_a_leaf_or_a_whole_branch_elsewhere() -> None:
    found = set(moves(SMALL))
    assert tokens("s( f( a? pick ) tuck )") in found  # tuck after the branch
    assert tokens("s( f( tuck a? pick ) )") in found  # tuck into the branch
    assert tokens("s( tuck f( a? ) pick )") in found  # pick out of the branch
    assert tokens("s( f( a? pick ) tuck )") in found  # the branch before tuck


def test_swaps_exchange_neighbouring_children() -> None:
    assert swaps(SMALL) == [tokens("s( f( a? pick ) tuck )"), tokens("s( tuck f( pick a? ) )")]


def test_guarded_branches_put_a_condition_and_an_action_in_a_new_branch_at_every_slot() -> None:
    found = guarded_branches(SMALL, ("a?", "b?"), ("tuck", "pick"))
    # under the Sequence a Fallback (act unless the condition holds), under the Fallback a Sequence
    assert tokens("s( f( b? pick ) tuck f( a? pick ) )") in found
    assert tokens("s( tuck f( a? pick ) f( a? tuck ) )") in found
    assert tokens("s( tuck f( s( b? tuck ) a? pick ) )") in found
    assert tokens("s( tuck f( a? pick s( a? pick ) ) )") in found
    assert len(found) == 6 * 2 * 2  # six child slots, two conditions, two actions
    assert all(len(option) == len(SMALL) + 4 for option in found)


def test_relocations_put_a_repeated_leaf_at_one_place() -> None:
    tree = tokens("s( f( a? s( tuck pick ) ) tuck pick )")
    found = set(relocations(tree))
    # tuck out of both places and back once: first, or only in the branch, or only at the end
    assert tokens("s( tuck f( a? s( pick ) ) pick )") in found
    assert tokens("s( f( a? s( tuck pick ) ) pick )") in found
    assert tokens("s( f( a? s( pick ) ) pick tuck )") in found
    assert all(option.count("tuck") == 1 or option.count("pick") == 1 for option in found)
    assert tree not in found and tokens("s( tuck tuck )") not in found


def test_relocations_drop_a_control_node_left_empty_and_skip_leaves_that_stand_once() -> None:
    tree = tokens("s( f( tuck ) a? tuck )")
    # without both tucks the Fallback is empty, so it goes too: s( a? ) has two slots
    assert set(relocations(tree)) == {tokens("s( tuck a? )"), tokens("s( a? tuck )")}
    assert relocations(SMALL) == []
    assert relocations(tokens("s( tuck tuck )")) == []


def test_neighbours_are_distinct_and_exclude_the_tree_itself() -> None:
    config = make_config({})
    vocabulary = config.load_task().pools[config.pool].vocabulary
    leaves = vocabulary.conditions + vocabulary.actions
    found = neighbours(FIG1, leaves)
    assert len(found) == len(set(found)) and FIG1 not in found
    # the expert's tree with a last retry of pick: one insertion away
    assert tokens(" ".join(FIG1[:-1]) + " pick )") in found
    checker = StructureChecker(vocabulary.conditions, vocabulary.actions)
    assert sum(checker.is_valid(option) for option in found) > 200


def test_paired_gain_is_the_mean_difference_and_its_standard_error() -> None:
    assert paired_gain([3.0, 3.0, 3.0], [1.0, 1.0, 1.0]) == (2.0, 0.0)
    mean, error = paired_gain([2.0, 0.0, 2.0, 0.0], [1.0, 1.0, 1.0, 1.0])
    assert mean == 0.0 and error == pytest.approx(0.5773502691896258)


def table_scorer(fitness):
    """Scores from a function of (tree, episode index)."""

    def score_on(trees: list[Tree], base: int, count: int) -> list[list[float]]:
        return [[fitness(tree, base + k) for k in range(count)] for tree in trees]

    return score_on


CHECKER = StructureChecker(("a?",), ("tuck", "pick"))
SETTINGS = {"screen_base": 0, "screen_count": 20, "check_base": 10**6, "check_count": 200, "shortlist": 3}


def test_polishing_follows_sure_gains_edit_by_edit_until_none_is_left() -> None:
    # each pick is worth 1 on every episode, each other leaf costs 0.1: more picks, no other leaves
    def fitness(tree: Tree, episode: int) -> float:
        return tree.count("pick") - 0.1 * (tree.count("tuck") + tree.count("a?"))

    said: list[str] = []
    result = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=6, budget=10**9, noisy=True, tell=said.append,
                    **SETTINGS)
    # first the two removals that lose nothing on any episode, then four more picks
    assert result.edits == 6 and result.tree.count("pick") == 5
    assert "tuck" not in result.tree and "a?" not in result.tree
    # the progress line names each edit taken and the new tree's estimate with its interval
    taken = [line for line in said if " taken " in line]
    assert len(taken) == 6 and taken[-1].startswith("polishing: edit 6 taken")
    assert taken[-1].endswith("best 5.00 [5.00, 5.00] on 200 ep")
    assert result.episodes > 0


def test_a_quick_screen_keeps_the_sure_gains_and_spends_fewer_episodes() -> None:
    def fitness(tree: Tree, episode: int) -> float:  # picks gain on every episode, plus noise
        noise = 0.3 if zlib.crc32(repr((tree, episode)).encode()) % 2 else -0.3
        return tree.count("pick") - 0.1 * (tree.count("tuck") + tree.count("a?")) + noise

    settings = {**SETTINGS, "shortlist": 1}  # a few dozen neighbours: the quick screen passes on a quarter
    full = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=4, budget=10**9, noisy=True, **settings)
    quick = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=4, budget=10**9, noisy=True,
                   quick_count=5, **settings)
    assert quick.tree.count("pick") == full.tree.count("pick") > SMALL.count("pick")
    assert quick.edits == full.edits and quick.episodes < full.episodes
    # a quick screen as long as the screen itself is no quick screen
    same = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=4, budget=10**9, noisy=True,
                  quick_count=settings["screen_count"], **settings)
    assert (same.tree, same.episodes) == (full.tree, full.episodes)


def test_polishing_takes_no_edit_whose_gain_is_luck() -> None:
    # every tree has the same mean; episodes add noise that differs from tree to tree
    def fitness(tree: Tree, episode: int) -> float:
        return 1.0 if zlib.crc32(repr((tree, episode)).encode()) % 2 else -1.0

    result = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=5, budget=10**9, noisy=True, **SETTINGS)
    assert result.edits == 0 and result.tree == SMALL


def test_polishing_starts_no_round_that_could_overrun_its_budget() -> None:
    def fitness(tree: Tree, episode: int) -> float:
        return float(tree.count("pick"))

    free = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=3, budget=10**9, noisy=True, **SETTINGS)
    assert free.edits == 3
    tight = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=3, budget=free.episodes - 1, noisy=True,
                   **SETTINGS)
    assert tight.edits < 3 and tight.episodes <= free.episodes - 1
    none = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=3, budget=10, noisy=True, **SETTINGS)
    assert none.edits == 0 and none.episodes == 0


@pytest.mark.parametrize("noisy", [True, False])
def test_guarded_branches_are_tried_when_no_single_edit_passes(noisy: bool) -> None:
    # only the whole branch s( a? pick ) inside the Fallback gains; every single edit loses
    branch = tokens("s( tuck f( s( a? pick ) a? pick ) )")

    def fitness(tree: Tree, episode: int) -> float:
        return 5.0 if tree == branch else 0.0 if tree == SMALL else -1.0

    settings = {**SETTINGS, "screen_count": 20 if noisy else 1}
    said: list[str] = []
    plain = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=3, budget=10**9, noisy=noisy, **settings)
    grown = polish(SMALL, table_scorer(fitness), CHECKER, LEAVES, rounds=3, budget=10**9, noisy=noisy,
                   branches=(("a?",), ("tuck", "pick")), tell=said.append, **settings)
    assert (plain.tree, plain.edits) == (SMALL, 0) and (grown.tree, grown.edits) == (branch, 1)
    assert any("guarded branches" in line for line in said)
    assert grown.episodes > plain.episodes


def test_polishing_without_faults_takes_the_best_neighbour_on_one_episode() -> None:
    config = make_config({"faults": "deterministic"})
    task = config.load_task()
    vocabulary = task.pools[config.pool].vocabulary
    scorer = make_task_scorer(task, config.faults, 1)

    def score_on(trees: list[Tree], base: int, count: int) -> list[list[float]]:
        episodes = [base + k for k in range(count)] * len(trees)
        values, _ = scorer([tree for tree in trees for _ in range(count)], episodes)
        return [list(values[k : k + count]) for k in range(0, len(values), count)]

    slow = FIG1[:4] + ("localise",) + FIG1[4:]  # localises twice: one tick and one node too many
    checker = StructureChecker(vocabulary.conditions, vocabulary.actions)
    result = polish(slow, score_on, checker, vocabulary.conditions + vocabulary.actions, screen_base=0,
                    screen_count=1, check_base=0, check_count=1, shortlist=1, rounds=5, budget=10**6, noisy=False)
    assert result.edits >= 1
    assert score_on([result.tree], 0, 1)[0][0] >= score_on([FIG1], 0, 1)[0][0] > score_on([slow], 0, 1)[0][0]


def test_the_default_preset_polishes_with_branches_and_the_older_presets_as_before() -> None:
    config = make_config({})
    assert DEFAULT_PRESET == "default" and config.preset == DEFAULT_PRESET
    assert config.plan_alternatives and config.episode_budget == 5_000_000
    assert make_config({"preset": "plan-racing-polish-branches"}).episode_budget == 7_000_000
    assert config.polish_edits > 0 and config.polish_branches and not config.simplify and config.search == "racing"
    assert config.polish_share == 0.6 and 0 < config.polish_quick_screen < config.polish_screen
    for preset in ("plan-racing", "racing", "paper", "authors-code"):
        values = make_config({"preset": preset}).to_dict()
        assert not set(POLISH_FIELDS) & set(values), preset  # their config.toml is the one written before
    older = make_config({"preset": "plan-racing-polish"})
    assert not older.polish_branches and older.polish_share == 0.4
    assert set(older.to_dict()) & set(POLISH_FIELDS) == set(POLISH_FIELDS) - {"polish_branches", "polish_quick_screen"}
    assert set(POLISH_FIELDS) <= set(config.to_dict())


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"polish_edits": -1}, "polish_edits must be from 0"),
        ({"polish_share": 0.0}, "polish_share must be above 0"),
        ({"polish_share": 1e9}, "polish_share must be above 0"),
        ({"polish_screen": 0}, "polish_screen must be from 1"),
        ({"polish_check": 0}, "polish_check must be from 1"),
        ({"polish_shortlist": 0}, "polish_shortlist must be from 1"),
        ({"polish_edits": 1.5}, "polish_edits must be a whole number"),
        ({"polish_branches": "yes"}, "polish_branches must be"),
        ({"polish_quick_screen": -1}, "polish_quick_screen must be from 0"),
    ],
)
def test_bad_polishing_settings_are_named(values: dict[str, object], message: str) -> None:
    with pytest.raises(EvobtError, match=message):
        make_config(values)


QUICK = {"generations": 40, "islands": 2, "select_episodes": 200, "confirm_episodes": 300, "final_episodes": 300,
         "polish_screen": 50, "polish_check": 1000, "polish_share": 20.0}


def test_a_polished_run_reports_its_edits_and_a_confirmed_tree(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    learn(make_config({**QUICK, "faults": "stoch3", "seed": 4, "plan_repair": False}), folder, quiet=True)
    best = json.loads((folder / "best.json").read_text())
    choice = best["final_choice"]
    assert choice["polish_edits"] >= 1 and choice["polished_fitness"] > choice["selected_fitness"]
    assert best["evaluations"] == QUICK["confirm_episodes"]
    low, high = best["fitness_ci95"]
    assert low <= best["fitness"] <= high
    assert json.loads((folder / "final.json").read_text())["text"] == best["text"]
