"""Operators never produce invalid trees, and each mutation kind does what it says."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from evobt.genome import is_valid, tree_length
from evobt.gp.paper.operators import ADD, CHANGE, DELETE, Operators
from evobt.gp.structure import StructureChecker
from evobt.rng import RandomStream
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.pools import pool

POOL = pool("scenario1")
LEAVES = set(POOL.leaves)


def make_operators(seed: int) -> Operators:
    return Operators(POOL.vocabulary.conditions, POOL.vocabulary.actions, RandomStream(seed))


def grown_tree(seed: int, steps: int) -> tuple[str, ...]:
    """A tree reached by a random walk of mutations from a random start."""
    ops = make_operators(seed)
    tree = ops.random_tree(4)
    for _ in range(steps):
        child = ops.mutate(tree, ops.rng.choice((CHANGE, ADD, ADD, DELETE)))
        if child is not None:
            tree = child
    return tree


@given(st.integers(0, 2**32), st.integers(1, 30))
def test_random_trees_are_valid_and_of_the_asked_length(seed: int, length: int) -> None:
    tree = make_operators(seed).random_tree(length)
    assert is_valid(tree, VOCABULARY, LEAVES)
    assert tree_length(tree) == length


@settings(max_examples=300)
@given(st.integers(0, 2**32), st.integers(0, 40), st.sampled_from((CHANGE, ADD, DELETE)))
def test_mutation_gives_a_valid_different_tree_or_none(seed: int, steps: int, kind: str) -> None:
    tree = grown_tree(seed, steps)
    ops = make_operators(seed + 1)
    for _ in range(20):
        child = ops.mutate(tree, kind)
        if child is None:
            continue
        assert child != tree
        assert is_valid(child, VOCABULARY, LEAVES), child


@settings(max_examples=300)
@given(st.integers(0, 2**32), st.integers(0, 30), st.integers(0, 30))
def test_crossover_gives_two_valid_trees_or_none(seed: int, steps_a: int, steps_b: int) -> None:
    first, second = grown_tree(seed, steps_a), grown_tree(seed + 7, steps_b)
    ops = make_operators(seed + 2)
    for _ in range(20):
        pair = ops.crossover(first, second)
        if pair is None:
            continue
        for child in pair:
            assert is_valid(child, VOCABULARY, LEAVES), child
        assert tree_length(pair[0]) + tree_length(pair[1]) == tree_length(first) + tree_length(second)


def test_mutation_kinds_change_the_length_as_named() -> None:
    tree = ("f(", "task_done?", "s(", "localise", "up", "pick", ")", ")")
    ops = make_operators(3)
    lengths = {ADD: set(), DELETE: set()}
    for kind in (ADD, DELETE):
        for _ in range(300):
            child = ops.mutate(tree, kind)
            if child is not None:
                lengths[kind].add(tree_length(child) - tree_length(tree))
    assert lengths[DELETE] == {-1}
    assert lengths[ADD] <= {1, 2} and 1 in lengths[ADD]


def test_deleting_a_control_node_hands_its_children_to_the_parent() -> None:
    tree = ("f(", "task_done?", "s(", "localise", "pick", ")", "place", ")")
    ops = make_operators(0)
    results = {ops.mutate(tree, DELETE) for _ in range(300)} - {None}
    assert ("f(", "task_done?", "localise", "pick", "place", ")") in results


def test_operators_use_only_pool_leaves() -> None:
    ops = make_operators(11)
    tree = ops.random_tree(4)
    for _ in range(500):
        child = ops.mutate(tree, ops.rng.choice((CHANGE, ADD, DELETE)))
        if child is not None:
            tree = child
            assert set(tree) - {"s(", "f(", ")"} <= LEAVES


@given(st.lists(st.sampled_from(sorted(VOCABULARY.leaves) + ["s(", "f(", ")"]), max_size=14))
def test_structure_checker_agrees_with_the_readable_rules(tokens: list[str]) -> None:
    checker = StructureChecker(VOCABULARY.conditions, VOCABULARY.actions)
    assert checker.is_valid(tuple(tokens)) == is_valid(tuple(tokens), VOCABULARY)
