"""Trees for the engine's differential tests, made without evobt's own generators.

``wild_trees`` ignores the GP's structural rules on purpose (a Sequence may hold a
Sequence, a condition may close a node, a leaf may repeat), so the engines are compared
on every shape the tick semantics must handle; ``deep_tree`` nests one node per level.
A seeded :class:`random.Random` makes each list the same in every run.
"""

from __future__ import annotations

import random

from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree


def wild_tree(rng: random.Random, leaves: tuple[str, ...], length: int) -> Tree:
    """A well-formed tree of about ``length`` nodes: leaves and nested nodes of either kind."""
    tokens = [rng.choice((SEQUENCE, FALLBACK))]
    open_children = [0]
    for _ in range(length - 1):
        if rng.random() < 0.25:
            open_children[-1] += 1
            tokens.append(rng.choice((SEQUENCE, FALLBACK)))
            open_children.append(0)
            continue
        tokens.append(rng.choice(leaves))
        open_children[-1] += 1
        if len(open_children) > 1 and rng.random() < 0.3:
            tokens.append(UP)
            open_children.pop()
    while open_children:
        if open_children[-1] == 0:
            tokens.append(rng.choice(leaves))
        tokens.append(UP)
        open_children.pop()
    return tuple(tokens)


def wild_trees(seed: int, leaves: tuple[str, ...], count: int, max_length: int = 40) -> list[Tree]:
    rng = random.Random(seed)
    return [wild_tree(rng, leaves, rng.randint(2, max_length)) for _ in range(count)]


def deep_tree(rng: random.Random, leaves: tuple[str, ...], depth: int) -> Tree:
    """``depth`` nested nodes of alternating kinds, each with up to three leaves beside its child."""
    opening: list[str] = []
    closing: list[str] = []
    for level in range(depth):
        opening += [SEQUENCE if level % 2 else FALLBACK, *rng.sample(leaves, rng.randint(0, 2))]
        closing = [*rng.sample(leaves, rng.randint(0, 1)), UP, *closing]
    return (*opening, rng.choice(leaves), *closing)


def mutants(tree: Tree, seed: int, leaves: tuple[str, ...], count: int) -> list[Tree]:
    """``count`` copies of ``tree`` with one to three leaves each replaced by another leaf:
    trees that mostly work, and so play long episodes."""
    rng = random.Random(seed)
    positions = [index for index, token in enumerate(tree) if token not in (SEQUENCE, FALLBACK, UP)]
    found = []
    for _ in range(count):
        tokens = list(tree)
        for position in rng.sample(positions, rng.randint(1, 3)):
            tokens[position] = rng.choice(leaves)
        found.append(tuple(tokens))
    return found
