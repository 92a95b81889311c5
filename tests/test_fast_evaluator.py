"""The compiled evaluator against the readable engine: identical results, tree by tree.

Trees come from three generators: random well-formed trees over the whole vocabulary
(single-child control nodes and lone leaves included), random edits of the reference
solutions, which reach the deep parts of the state machine (picks, places, drops while
moving, drops by the arm), and the GP's own operators. Every scenario, fault level and delta 0/150 is covered, and
results are compared with ==.
"""

from __future__ import annotations

import itertools
import random

import pytest

from evobt.errors import TreeError
from evobt.evaluate import evaluate
from evobt.evaluate.evaluators import ReferenceEvaluator, get_evaluator
from evobt.genome.forms import read_tree
from evobt.genome.rules import check_well_formed
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.faults import FAULT_LEVELS
from evobt.tasks.pickplace.settings import PickPlaceSettings

fast = pytest.importorskip("evobt.fast.evaluator", reason="the compiled evaluator was not built", exc_type=ImportError)

LEAVES = VOCABULARY.leaves
REFERENCE_TREES = [
    ("f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )", 1, -15.014),
    (
        "f( task_done? s( localise up f( have_block? s( tuck move_pick_s ) ) down pick move_place_s place ) )",
        1,
        -25.014,
    ),
    (
        "f( task_done? s( up f( have_block? s( localise table1_visited? move_pick0 ) "
        "s( tuck table2_visited? f( move_pick1 ) ) move_pick2 ) down pick move_place place ) )",
        2,
        -24.194,
    ),
    (
        "f( task_done? s( up localise f( have_block? s( tuck cube0_placed? move_pick2 ) "
        "s( cube1_placed? move_pick0 ) move_pick1 ) down pick move_place place ) )",
        3,
        -35.043,
    ),
]
SOLUTIONS = [read_tree(text, VOCABULARY) for text, _, _ in REFERENCE_TREES]
SETTINGS = [
    PickPlaceSettings.of(scenario, level, delta)
    for scenario, level, delta in itertools.product((1, 2, 3), FAULT_LEVELS, (0.0, 150.0))
]


def random_tree(rng: random.Random, size: int) -> Tree:
    """A random well-formed tree of about ``size`` nodes; any leaf, any control node."""
    if size <= 1 or rng.random() < 0.15:
        return (rng.choice(LEAVES),)
    children: list[Tree] = []
    budget = size - 1
    while budget > 0 and (not children or rng.random() < 0.75):
        part = rng.randint(1, budget)
        child = random_tree(rng, part) if rng.random() < 0.35 else (rng.choice(LEAVES),)
        children.append(child)
        budget -= len([token for token in child if token != UP])
    return (rng.choice((SEQUENCE, FALLBACK)), *itertools.chain.from_iterable(children), UP)


def edited_tree(rng: random.Random, tree: Tree, edits: int) -> Tree:
    """``tree`` after a few random edits that keep it well-formed."""
    tokens = list(tree)
    for _ in range(edits):
        leaves = [index for index, token in enumerate(tokens) if token not in (SEQUENCE, FALLBACK, UP)]
        index = rng.choice(leaves)
        kind = rng.randrange(4)
        if kind == 0:
            tokens[index] = rng.choice(LEAVES)
        elif kind == 1:
            tokens.insert(index + rng.randint(0, 1), rng.choice(LEAVES))
        elif kind == 2:
            tokens[index : index + 1] = [rng.choice((SEQUENCE, FALLBACK)), tokens[index], UP]
        else:
            candidate = tokens[:index] + tokens[index + 1 :]
            if _well_formed(candidate):
                tokens = candidate
    return tuple(tokens)


def _well_formed(tokens: list[str] | Tree) -> bool:
    try:
        check_well_formed(tokens, VOCABULARY)
    except TreeError:
        return False
    return True


def test_generators_make_well_formed_trees_over_the_whole_vocabulary() -> None:
    rng = random.Random(1)
    trees = [random_tree(rng, rng.randint(1, 25)) for _ in range(400)]
    trees += [edited_tree(rng, rng.choice(SOLUTIONS), 3) for _ in range(400)]
    assert all(_well_formed(tree) for tree in trees)
    assert set(LEAVES) <= {token for tree in trees for token in tree}
    assert any(len(tree) == 1 for tree in trees)
    assert any(
        tree[index] in (SEQUENCE, FALLBACK) and tree[index + 2] == UP
        for tree in trees
        for index in range(len(tree) - 2)
    )


def _compare(trees: list[Tree], seed: int) -> None:
    reference = ReferenceEvaluator()
    evaluator = fast.FastEvaluator()
    mismatches = []
    for number, tree in enumerate(trees):
        settings = SETTINGS[number % len(SETTINGS)]
        episodes = [number % 7, 100 + number, 1000 + 3 * number]
        expected = reference.score(tree, settings, seed, episodes)
        got = evaluator.score(tree, settings, seed, episodes)
        if got != expected:
            mismatches.append((tree, settings, expected, got))
    assert not mismatches, f"{len(mismatches)} mismatches, first: {mismatches[0]}"


@pytest.mark.parametrize("chunk", range(6))
def test_random_trees_score_identically(chunk: int) -> None:
    rng = random.Random(100 + chunk)
    _compare([random_tree(rng, rng.randint(1, 30)) for _ in range(500)], seed=chunk)


@pytest.mark.parametrize("chunk", range(4))
def test_edited_solutions_score_identically(chunk: int) -> None:
    rng = random.Random(200 + chunk)
    trees = [edited_tree(rng, SOLUTIONS[k % 4], rng.randint(1, 4)) for k in range(300)]
    _compare(trees, seed=10 + chunk)


def gp_sampled_trees(pool_name: str, seed: int, count: int) -> list[Tree]:
    """Trees as a GP run meets them: random initial trees, then chains of mutations and crossovers."""
    from evobt.gp.paper.operators import ADD, CHANGE, DELETE, Operators
    from evobt.rng import RandomStream
    from evobt.tasks.pickplace.pools import pool

    vocabulary = pool(pool_name).vocabulary
    rng = RandomStream(seed)
    ops = Operators(vocabulary.conditions, vocabulary.actions, rng)
    population = [ops.random_tree(4) for _ in range(20)]
    seen: list[Tree] = []
    while len(seen) < count:
        if rng.random() < 0.3:
            pair = ops.crossover(rng.choice(population), rng.choice(population))
            children = list(pair) if pair else []
        else:
            child = ops.mutate(rng.choice(population), rng.choice((CHANGE, ADD, ADD, DELETE)))
            children = [child] if child else []
        for child in children:
            population[rng.below(len(population))] = child
            seen.append(child)
    return seen[:count]


@pytest.mark.parametrize("pool_name", ["scenario1-high-noise", "scenario1-safety", "scenario2", "scenario3"])
def test_gp_sampled_trees_score_identically(pool_name: str) -> None:
    pytest.importorskip("evobt.gp.paper.operators")
    _compare(gp_sampled_trees(pool_name, seed=len(pool_name), count=250), seed=20)


@pytest.mark.parametrize(("text", "scenario", "expected"), REFERENCE_TREES)
def test_reference_trees(text: str, scenario: int, expected: float) -> None:
    fast_result = evaluate(text, scenario=scenario, engine="fast")
    assert fast_result.fitness_mean == pytest.approx(expected, abs=0.05)
    assert fast_result.completed_fraction == 1.0
    assert fast_result.fitness == evaluate(text, scenario=scenario, engine="reference").fitness


@pytest.mark.parametrize("settings", [s for s in SETTINGS if s.delta == 150.0 or s.faults.name != "safety"])
def test_solutions_agree_on_many_episodes(settings: PickPlaceSettings) -> None:
    tree = SOLUTIONS[settings.scenario - 1] if settings.scenario > 1 else SOLUTIONS[0]
    episodes = range(40)
    assert fast.FastEvaluator().score(tree, settings, 3, episodes) == ReferenceEvaluator().score(
        tree, settings, 3, episodes
    )


RARE_PATHS = [
    "s( localise up tuck move_pick0 down pick up move_spawn )",  # holding a cube at the spawn
    "s( localise up tuck move_pick0 down pick tuck localise )",  # the arm drops a held cube
    "s( f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) ) "
    "tuck pick stretch )",  # picked back from the goal, then dropped by the arm
    "s( localise up tuck move_pick0 down pick up move_rand_3 move_place down place )",  # long carries
    "f( s( localise up tuck move_pick2 down pick up move_place_s down place ) move_pick_s )",
]


@pytest.mark.parametrize("text", RARE_PATHS)
def test_hand_made_trees_through_rare_paths(text: str) -> None:
    tree = read_tree(text, VOCABULARY)
    reference = ReferenceEvaluator()
    evaluator = fast.FastEvaluator()
    for settings in SETTINGS:
        assert evaluator.score(tree, settings, 6, range(30)) == reference.score(tree, settings, 6, range(30)), settings


def test_batch_equals_tree_by_tree_in_any_order() -> None:
    rng = random.Random(5)
    trees = [edited_tree(rng, SOLUTIONS[0], 2) for _ in range(50)] + [SOLUTIONS[0]] * 3
    episodes = [rng.randrange(1000) for _ in trees]
    settings = PickPlaceSettings.of(1, "stoch3")
    fitness, completed = fast.score_batch(trees, settings, 9, episodes)
    evaluator = fast.FastEvaluator()
    one_by_one = [evaluator.score(tree, settings, 9, [episode]) for tree, episode in zip(trees, episodes, strict=True)]
    assert fitness == [result[0][0] for result in one_by_one]
    assert completed == [result[1][0] for result in one_by_one]
    reversed_fitness, _ = fast.score_batch(trees[::-1], settings, 9, episodes[::-1])
    assert reversed_fitness == fitness[::-1]
    assert evaluator.score_batch(trees, settings, 9, episodes) == (fitness, completed)


def test_encoded_trees_and_score_each() -> None:
    settings = PickPlaceSettings.of(3, "stoch4")
    encoded = [fast.encode(tree) for tree in SOLUTIONS]
    assert [fast.decode(codes) for codes in encoded] == SOLUTIONS
    episodes = [1, 2, 3, 4]
    assert fast.score_batch(encoded, settings, 4, episodes) == fast.score_batch(SOLUTIONS, settings, 4, episodes)
    each = fast.score_each(SOLUTIONS, settings, 4, range(5))
    assert each == [ReferenceEvaluator().score(tree, settings, 4, range(5)) for tree in SOLUTIONS]


def test_auto_prefers_the_compiled_engine() -> None:
    assert get_evaluator("auto").name == "fast"


def test_seeds_and_episode_indices_of_any_size() -> None:
    settings = PickPlaceSettings.of(1, "stoch3")
    episodes = [0, 2**63 - 1, 2**64 + 5, -3]
    for seed in (0, 2**63 - 1):
        assert fast.FastEvaluator().score(SOLUTIONS[0], settings, seed, episodes) == ReferenceEvaluator().score(
            SOLUTIONS[0], settings, seed, episodes
        )


def test_trees_deeper_than_the_compiled_recursion_use_the_readable_engine() -> None:
    depth = 5001
    tree = tuple(SEQUENCE if level % 2 else FALLBACK for level in range(depth)) + ("localise",) + (UP,) * depth
    settings = PickPlaceSettings.of(1, "stoch3")
    expected = ReferenceEvaluator().score(tree, settings, 0, [0, 1])
    assert fast.FastEvaluator().score(tree, settings, 0, [0, 1]) == expected


def test_token_soup_is_scored_or_refused_never_a_crash() -> None:
    rng = random.Random(8)
    alphabet = [SEQUENCE, FALLBACK, UP, UP, *LEAVES[:6]]
    settings = PickPlaceSettings.of(1, "deterministic")
    refused = 0
    for _ in range(3000):
        soup = tuple(rng.choice(alphabet) for _ in range(rng.randint(0, 7)))
        if _well_formed(soup):
            assert fast.FastEvaluator().score(soup, settings, 0, [0]) == ReferenceEvaluator().score(
                soup, settings, 0, [0]
            )
        else:
            refused += 1
            with pytest.raises(ValueError):
                fast.FastEvaluator().score(soup, settings, 0, [0])
    assert refused > 1000


def test_no_episodes_is_no_work() -> None:
    assert fast.FastEvaluator().score(("s(", ")"), PickPlaceSettings(), 0, []) == ([], [])
    assert fast.score_batch([], PickPlaceSettings(), 0, []) == ([], [])


@pytest.mark.parametrize("bad", [("move_pick9",), ("s(", 7, ")"), "up", (SEQUENCE, "up", UP, UP)])
def test_unknown_tokens_and_strings_are_refused(bad: object) -> None:
    with pytest.raises((ValueError, TypeError)):
        fast.FastEvaluator().score(bad, PickPlaceSettings(), 0, [0])
