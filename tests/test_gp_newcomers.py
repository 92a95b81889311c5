"""The racing search's newcomers: grafts and fresh random trees, compiled exactly as defined in Python."""

from __future__ import annotations

import random

import pytest

from evobt.genome.tokens import Vocabulary
from evobt.gp.config import make_config
from evobt.gp.paper.operators import Operators
from evobt.gp.racing.newcomers import PythonNewcomers, make_newcomers
from evobt.gp.structure import StructureChecker
from evobt.rng import RandomStream
from test_gp_variation_compiled import VOCABULARIES, grown_population, scored_around

compiled = pytest.importorskip("evobt.fast.variation", reason="the compiled variation is not built")


def both(config, vocabulary: Vocabulary) -> tuple[PythonNewcomers, object]:
    python = make_newcomers(config, vocabulary.conditions, vocabulary.actions, compiled=False)
    fast = make_newcomers(config, vocabulary.conditions, vocabulary.actions, compiled=True)
    assert isinstance(python, PythonNewcomers) and isinstance(fast, compiled.CompiledNewcomers)
    return python, fast


def random_case(seed: int) -> tuple[object, Vocabulary, Operators, random.Random]:
    rng = random.Random(seed)
    name = rng.choice(list(VOCABULARIES))
    config = make_config(
        {
            "population": rng.choice((4, 7, 30)),
            "control_probability": rng.choice((0.0, 0.5, 1.0)),
            "condition_probability": rng.choice((0.0, 0.3, 1.0)),
        }
    )
    vocabulary = VOCABULARIES[name]
    return config, vocabulary, Operators(vocabulary.conditions, vocabulary.actions, RandomStream(seed)), rng


@pytest.mark.parametrize("chunk", range(4))
def test_compiled_grafts_are_the_python_grafts_with_the_same_draws(chunk: int) -> None:
    made = 0
    for case in range(200):
        config, vocabulary, ops, rng = random_case(chunk * 1000 + case)
        population = grown_population(ops, config.population, rng.choice((0, 3, 30)))
        brood = grown_population(ops, rng.choice((0, 5)), 10)
        fitness = [float(rng.randint(-6, 0)) for _ in population]
        scored = scored_around(ops, population, rng) if rng.random() < 0.7 else {}
        count = rng.randint(0, len(population))
        python, fast = both(config, vocabulary)
        state = rng.getrandbits(64)
        python_rng, fast_rng = RandomStream(state), RandomStream(state)
        expected = python.grafts(population, fitness, count, brood, python_rng, scored)
        assert fast.grafts(population, fitness, count, brood, fast_rng, scored) == expected
        assert fast_rng.state == python_rng.state
        checker = StructureChecker(vocabulary.conditions, vocabulary.actions)
        assert all(checker.is_valid(child) for child in expected)
        assert not set(expected) & (set(population) | set(brood) | set(scored))
        assert len(set(expected)) == len(expected) <= count
        made += len(expected)
    assert made > 1000


@pytest.mark.parametrize("chunk", range(2))
def test_compiled_random_trees_are_the_python_ones_with_the_same_draws(chunk: int) -> None:
    for case in range(150):
        config, vocabulary, ops, rng = random_case(chunk * 1000 + case)
        length = rng.choice((1, 2, 3, 5, 8))
        initial = grown_population(ops, rng.choice((0, 1, 3)), 5)
        scored = {ops.random_tree(length): 1 for _ in range(rng.choice((0, 50, 2000)))}
        total = rng.choice((len(initial), 10, 30))
        python, fast = both(config, vocabulary)
        state = rng.getrandbits(64)
        python_rng, fast_rng = RandomStream(state), RandomStream(state)
        expected = python.random_trees(initial, total, length, python_rng, scored)
        assert fast.random_trees(initial, total, length, fast_rng, scored) == expected
        assert fast_rng.state == python_rng.state
        assert expected[: len(initial)] == initial and len(expected) == max(total, len(initial))


def test_random_trees_are_distinct_and_fresh_until_none_is_left() -> None:
    """Every tree of one action is scored: each draw then keeps its last, refused, attempt."""
    vocabulary = Vocabulary(("ready?",), ("left", "right"))
    config = make_config({})
    python, fast = both(config, vocabulary)
    trees = python.random_trees([], 6, 3, RandomStream(1), {})
    assert len(set(trees)) == 6 and all(len(tree) - tree.count(")") == 3 for tree in trees)
    scored = {("left",): 1, ("right",): 1}
    for newcomers in (python, fast):
        assert sorted(set(newcomers.random_trees([], 4, 1, RandomStream(2), scored))) <= [("left",), ("right",)]


def test_grafts_of_the_paper_tree_add_a_three_to_five_node_branch() -> None:
    vocabulary = VOCABULARIES["scenario1"]
    python, fast = both(make_config({}), vocabulary)
    tree = ("s(", "f(", "have_block?", "pick", ")", "place", ")")
    for seed in range(50):
        rng = RandomStream(seed)
        for child in fast.grafts([tree], [0.0], 1, [], rng, {}):
            added = (len(child) - child.count(")")) - (len(tree) - tree.count(")"))
            assert 3 <= added <= 5  # the branch's 3 or 4 nodes, and a new parent when wrapping


def test_trees_the_compiled_code_does_not_handle_go_to_the_python_definition() -> None:
    vocabulary = VOCABULARIES["scenario1"]
    python, fast = both(make_config({}), vocabulary)
    population = [("s(", "up", "down", ")"), ("s(", "pick", "place", ")")]
    foreign = [("s(", "jump", "down", ")")]
    for args in ((population, [0.0, -1.0], 2, foreign), (foreign + population[:1], [0.0, -1.0], 2, [])):
        python_rng, fast_rng = RandomStream(4), RandomStream(4)
        assert fast.grafts(*args, fast_rng, {}) == python.grafts(*args, python_rng, {})
        assert fast_rng.state == python_rng.state
    python_rng, fast_rng = RandomStream(4), RandomStream(4)
    assert fast.random_trees(foreign, 5, 4, fast_rng, {}) == python.random_trees(foreign, 5, 4, python_rng, {})
    assert fast_rng.state == python_rng.state
