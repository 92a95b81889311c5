"""The standard benchmark set: random valid trees of the scenario-1 pool, plus the Fig. 1 tree.

Trees obey the structural rules of spec section 1 (what learning produces), so the set
looks like the trees a GP run scores. A fixed seed makes the set the same on every
machine and in every run.
"""

from __future__ import annotations

import random

from evobt.genome.forms import read_tree
from evobt.genome.rules import is_valid
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree, tree_length
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.pools import pool

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
STANDARD_SEED = 2021
STANDARD_COUNT = 1000
MIN_LENGTH, MAX_LENGTH = 4, 25
POOL = "scenario1"


def _children(
    rng: random.Random, kind: str, size: int, conditions: tuple[str, ...], actions: tuple[str, ...]
) -> list[str]:
    """Tokens of the children of a ``kind`` node whose subtree has ``size`` nodes in all."""
    tokens: list[str] = []
    remaining = size - 1
    previous = ""
    while remaining > 0:
        part = 1 if remaining == 1 or rng.random() < 0.6 else rng.randint(2, remaining)
        remaining -= part
        if part >= 2:
            inner = FALLBACK if kind == SEQUENCE else SEQUENCE
            tokens += [inner, *_children(rng, inner, part, conditions, actions), UP]
            previous = ""
            continue
        choices = conditions + actions if remaining > 0 else actions
        leaf = rng.choice([token for token in choices if token != previous])
        tokens.append(leaf)
        previous = leaf
    return tokens


def random_valid_tree(rng: random.Random, length: int, leaves: tuple[str, ...]) -> Tree:
    """A tree of ``length`` nodes over ``leaves`` that keeps every structural rule."""
    conditions = tuple(token for token in leaves if VOCABULARY.is_condition(token))
    actions = tuple(token for token in leaves if VOCABULARY.is_action(token))
    root = rng.choice((SEQUENCE, FALLBACK))
    return (root, *_children(rng, root, length, conditions, actions), UP)


def standard_trees(count: int = STANDARD_COUNT, seed: int = STANDARD_SEED) -> list[Tree]:
    """``count`` random valid trees of lengths 4 to 25 from the scenario-1 pool, then the Fig. 1 tree."""
    leaves = pool(POOL).leaves
    rng = random.Random(seed)
    trees = [random_valid_tree(rng, rng.randint(MIN_LENGTH, MAX_LENGTH), leaves) for _ in range(count)]
    trees.append(read_tree(FIG1, VOCABULARY))
    for tree in trees:
        if not is_valid(tree, VOCABULARY, leaves) or not MIN_LENGTH <= tree_length(tree) <= MAX_LENGTH:
            raise AssertionError(f"benchmark tree breaks the rules: {tree}")
    return trees
