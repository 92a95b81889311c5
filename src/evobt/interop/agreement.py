"""How closely an engine agrees with the reference engine, tree by tree.

Every engine scores episode ``k`` of a tree from the same random stream ``(seed, k)``,
so two engines with the same semantics give bit-identical per-episode fitness. This
module scores trees with both and counts how many agree exactly, how many agree in
completion, and how many agree in mean fitness within a relative tolerance.

    python -m evobt.interop.agreement --engine btcpp --trees 1000
"""

from __future__ import annotations

import argparse
import json
import math
import random
from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass, field

from evobt.errors import TreeError
from evobt.evaluate.evaluators import get_evaluator
from evobt.genome.rules import check_well_formed
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree, Vocabulary
from evobt.tasks.pickplace.pools import pool
from evobt.tasks.pickplace.settings import PickPlaceSettings

# The solutions of the core issue's reference table, with their scenario.
REFERENCE_SOLUTIONS: tuple[tuple[str, int], ...] = (
    ("f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )", 1),
    ("f( task_done? s( localise up f( have_block? s( tuck move_pick_s ) ) down pick move_place_s place ) )", 1),
    (
        "f( task_done? s( up f( have_block? s( localise table1_visited? move_pick0 ) s( tuck table2_visited? "
        "f( move_pick1 ) ) move_pick2 ) down pick move_place place ) )",
        2,
    ),
    (
        "f( task_done? s( up localise f( have_block? s( tuck cube0_placed? move_pick2 ) s( cube1_placed? "
        "move_pick0 ) move_pick1 ) down pick move_place place ) )",
        3,
    ),
)


def random_tree(rng: random.Random, vocabulary: Vocabulary, max_depth: int = 4, max_children: int = 5) -> Tree:
    """A random tree that keeps the GP's structural rules (spec section 1).

    The root has at least two children. Control nodes alternate kind with depth, no condition is a last child and no two
    identical conditions are adjacent; leaves are drawn uniformly from ``vocabulary``.
    """
    actions = vocabulary.actions
    leaves = vocabulary.leaves

    def subtree(kind: str, depth: int) -> list[str]:
        tokens = [kind]
        count = rng.randint(2 if depth == 1 else 1, max_children)
        previous: str | None = None
        for index in range(count):
            last = index == count - 1
            if depth < max_depth and rng.random() < 0.3:
                tokens += subtree(FALLBACK if kind == SEQUENCE else SEQUENCE, depth + 1)
                previous = None
                continue
            choices = actions if last else [leaf for leaf in leaves if leaf != previous or leaf in actions]
            previous = rng.choice(choices)
            tokens.append(previous)
        return tokens + [UP]

    return tuple(subtree(rng.choice((SEQUENCE, FALLBACK)), 1))


def random_trees(count: int, seed: int, pools: Sequence[str] = ("scenario1", "scenario1-high-noise")) -> list[Tree]:
    """``count`` random trees, drawn in turn from each pool's leaves."""
    rng = random.Random(seed)
    vocabularies = [pool(name).vocabulary for name in pools]
    return [random_tree(rng, vocabularies[index % len(vocabularies)]) for index in range(count)]


def mutated_trees(bases: Sequence[Tree], count: int, seed: int, vocabulary: Vocabulary) -> list[Tree]:
    """``count`` near-copies of good trees: one or two leaves replaced, dropped or added.

    Random trees almost never finish the task; these mostly do, or nearly do, so the
    comparison also covers trees that pick, carry and place.
    """
    rng = random.Random(seed)
    result: list[Tree] = []
    while len(result) < count:
        tokens = list(rng.choice(bases))
        for _ in range(rng.choice((1, 1, 2))):
            leaves = [index for index, token in enumerate(tokens) if token not in (SEQUENCE, FALLBACK, UP)]
            where = rng.choice(leaves)
            change = rng.random()
            if change < 0.5:
                tokens[where] = rng.choice(vocabulary.leaves)
            elif change < 0.75:
                only_child = tokens[where - 1] in (SEQUENCE, FALLBACK) and tokens[where + 1] == UP
                if not only_child:
                    del tokens[where]
            else:
                tokens.insert(where, rng.choice(vocabulary.leaves))
        if is_well_formed(tokens, vocabulary):
            result.append(tuple(tokens))
    return result


def is_well_formed(tokens: Sequence[str], vocabulary: Vocabulary) -> bool:
    try:
        check_well_formed(tokens, vocabulary)
    except TreeError:
        return False
    return True


@dataclass
class Agreement:
    """Counts over trees of how an engine compares with the reference.

    ``completing`` counts trees that finish the task in at least one reference episode;
    ``identical`` those whose per-episode fitness and completion are bit-identical.
    """

    engine: str
    settings: str
    episodes: int
    trees: int = 0
    completing: int = 0
    identical: int = 0
    same_completion: int = 0
    fitness_within_1pct: int = 0
    max_relative_difference: float = 0.0
    differing: list[str] = field(default_factory=list)

    def add(self, tree: Tree, reference: tuple[list[float], list[bool]], other: tuple[list[float], list[bool]]) -> None:
        self.trees += 1
        reference_mean = math.fsum(reference[0]) / len(reference[0])
        other_mean = math.fsum(other[0]) / len(other[0])
        relative = abs(other_mean - reference_mean) / max(abs(reference_mean), 1e-12)
        self.max_relative_difference = max(self.max_relative_difference, relative)
        self.completing += any(reference[1])
        self.identical += reference == other
        self.same_completion += reference[1] == other[1]
        self.fitness_within_1pct += relative <= 0.01
        if reference != other and len(self.differing) < 20:
            self.differing.append(" ".join(tree))

    def summary(self) -> dict[str, object]:
        return asdict(self)


def measure(
    trees: Iterable[Tree], engine: str, settings: PickPlaceSettings, seed: int = 0, episodes: int = 10
) -> Agreement:
    """Score each tree with ``engine`` and with the reference on the same episodes."""
    reference = get_evaluator("reference")
    other = get_evaluator(engine)
    label = f"scenario {settings.scenario}, {settings.faults.name}, delta {settings.delta:g}"
    result = Agreement(engine, label, episodes)
    indices = range(episodes)
    for tree in trees:
        result.add(tree, reference.score(tree, settings, seed, indices), other.score(tree, settings, seed, indices))
    return result


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description="agreement of an engine with the reference engine")
    parser.add_argument("--engine", default="btcpp")
    parser.add_argument("--set", choices=("random", "mutated"), default="random", help="random trees or near-solutions")
    parser.add_argument("--trees", type=int, default=1000)
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--faults", default="stoch3")
    parser.add_argument("--scenario", type=int, default=1)
    parser.add_argument("--delta", type=float, default=0.0)
    args = parser.parse_args(argv)
    if args.set == "random":
        trees = random_trees(args.trees, args.seed)
    else:
        bases = [tuple(text.split()) for text, scenario in REFERENCE_SOLUTIONS if scenario == args.scenario]
        trees = mutated_trees(bases, args.trees, args.seed, pool(f"scenario{args.scenario}").vocabulary)
    settings = PickPlaceSettings.of(args.scenario, args.faults, args.delta)
    print(json.dumps(measure(trees, args.engine, settings, args.seed, args.episodes).summary()))


if __name__ == "__main__":
    main()
