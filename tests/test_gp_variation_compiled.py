"""The compiled variation makes exactly the offspring of the Python definition, with the same draws."""

from __future__ import annotations

import json
import random
import subprocess
import sys
from pathlib import Path

import pytest

from evobt.genome.tokens import Vocabulary
from evobt.gp import compiled as gp_compiled
from evobt.gp.cache import FitnessCache
from evobt.gp.compiled import VARIATION_ENV
from evobt.gp.config import PRESETS, LearnConfig, make_config
from evobt.gp.paper.operators import ADD, CHANGE, DELETE, Operators
from evobt.gp.paper.selection import tournament
from evobt.gp.paper.variation import PythonVariation, make_tournament, make_variation
from evobt.learn import learn
from evobt.rng import RandomStream
from evobt.tasks.pickplace.pools import pool
from evobt.tasks.registry import load_task
from support import log_without_wall

compiled = pytest.importorskip("evobt.fast.variation", reason="the compiled variation is not built")
CompiledVariation = compiled.CompiledVariation

POOLS = ("scenario1", "scenario1-high-noise", "scenario3", "scenario2", "scenario1-safety")
VOCABULARIES: dict[str, Vocabulary] = {
    **{name: pool(name).vocabulary for name in POOLS},
    **{f"bricks-{name}": entry.vocabulary for name, entry in load_task("bricks").pools.items()},
    "actions-only": Vocabulary((), ("left", "right", "wait")),
}


def grown_population(ops: Operators, size: int, steps: int) -> list[tuple[str, ...]]:
    """Distinct trees, each a random tree followed by a random walk of mutations."""
    trees: list[tuple[str, ...]] = []
    while len(trees) < size:
        tree = ops.random_tree(1 + ops.rng.below(6))
        for _ in range(ops.rng.below(steps + 1)):
            child = ops.mutate(tree, ops.rng.choice((CHANGE, ADD, ADD, DELETE)))
            if child is not None:
                tree = child
        if tree not in trees:
            trees.append(tree)
    return trees


def scored_around(ops: Operators, population: list[tuple[str, ...]], rng: random.Random) -> dict[tuple[str, ...], int]:
    """A cache of the population and many of its mutants, as a run has scored them."""
    scored = {tree: 1 for tree in population}
    for _ in range(rng.choice((10, 100, 400))):
        child = ops.mutate(rng.choice(population), rng.choice((CHANGE, ADD, DELETE)))
        if child is not None:
            scored[child] = 1
    return scored


def both(config: LearnConfig, vocabulary: Vocabulary) -> tuple[PythonVariation, CompiledVariation]:
    return (
        make_variation(config, vocabulary.conditions, vocabulary.actions, compiled=False),
        make_variation(config, vocabulary.conditions, vocabulary.actions, compiled=True),
    )


def assert_same(
    python: PythonVariation,
    fast: CompiledVariation,
    population: list[tuple[str, ...]],
    fitness: list[float],
    state: int,
    scored: dict[tuple[str, ...], int] | None,
) -> tuple[list[tuple[str, ...]], list[tuple[str, ...]]]:
    python_rng, fast_rng = RandomStream(state), RandomStream(state)
    expected = python.offspring(population, fitness, python_rng, scored)
    got = fast.offspring(population, fitness, fast_rng, scored)
    assert got == expected
    assert fast_rng.state == python_rng.state
    return expected


@pytest.mark.parametrize("chunk", range(8))
def test_random_populations_give_identical_offspring_and_stream(chunk: int) -> None:
    rng = random.Random(chunk)
    made = 0
    for case in range(300):
        name = rng.choice(list(VOCABULARIES))
        config = make_config(
            {
                "population": rng.choice((4, 5, 7, 11, 30, 31)),
                "preset": rng.choice(list(PRESETS)),
                "crossover_rounds": rng.choice((1, 2, 3)),
                "control_probability": rng.choice((0.0, 0.5, 0.9, 1.0)),
                "condition_probability": rng.choice((0.0, 0.3, 1.0)),
            }
        )
        vocabulary = VOCABULARIES[name]
        ops = Operators(vocabulary.conditions, vocabulary.actions, RandomStream(chunk * 1000 + case))
        population = grown_population(ops, config.population, rng.choice((0, 3, 30, 150)))
        fitness = [float(rng.randint(-6, 0)) for _ in population]
        scored = scored_around(ops, population, rng) if rng.random() < 0.5 else None
        python, fast = both(config, vocabulary)
        crossover_children, mutation_children = assert_same(
            python, fast, population, fitness, rng.getrandbits(64), scored
        )
        made += len(crossover_children) + len(mutation_children)
    assert made > 1000


def test_a_growing_cache_over_many_generations_is_refused_alike() -> None:
    """One scored mapping grows between calls, as a run's cache does."""
    config = make_config({"faults": "deterministic"})
    python, fast = both(config, VOCABULARIES["scenario1"])
    vocabulary = pool("scenario1").vocabulary
    ops = Operators(vocabulary.conditions, vocabulary.actions, RandomStream(5))
    population = grown_population(ops, config.population, 10)
    scored = {tree: 1 for tree in population}
    choose = random.Random(5)
    for generation in range(150):
        fitness = [-float(len(tree)) for tree in population]
        crossover_children, mutation_children = assert_same(python, fast, population, fitness, generation, scored)
        offspring = crossover_children + mutation_children
        for tree in offspring:
            scored[tree] = 1
        population = choose.sample(population + offspring, config.population)


def test_a_cache_that_shrinks_or_changes_is_looked_up_again() -> None:
    config = make_config({"faults": "deterministic"})
    python, fast = both(config, VOCABULARIES["scenario1"])
    vocabulary = pool("scenario1").vocabulary
    ops = Operators(vocabulary.conditions, vocabulary.actions, RandomStream(9))
    population = grown_population(ops, config.population, 8)
    fitness = [float(k % 5) for k in range(len(population))]
    scored = scored_around(ops, population, random.Random(9))
    assert_same(python, fast, population, fitness, 1, scored)
    smaller = dict(list(scored.items())[: len(population)])
    scored.clear()
    scored.update(smaller)
    assert_same(python, fast, population, fitness, 1, scored)
    assert_same(python, fast, population, fitness, 1, dict(smaller))
    assert_same(python, fast, population, fitness, 1, None)


def outcome(variation: object, population: list[tuple[str, ...]], fitness: list[float]) -> tuple[object, int]:
    rng = RandomStream(3)
    try:
        made: object = variation.offspring(population, fitness, rng, None)  # type: ignore[attr-defined]
    except Exception as exc:  # noqa: BLE001 - the same failure is expected of both
        made = type(exc)
    return made, rng.state


@pytest.mark.parametrize(
    "population",
    [
        [("s(", "up", "jump", ")"), ("f(", "task_done?", "pick", ")"), ("down",), ("s(", "pick", "place", ")")],
        [("s(", "up", ")", "down"), ("f(", "task_done?", "pick", ")"), ("down",), ("s(", "pick", "place", ")")],
        [("s(", "up", "down", ")"), ("f(", "task_done?", "pick", ")"), ("down",)],
        [("s(", "up", "down", ")"), ["f(", "task_done?", "pick", ")"], ("down",), ("s(", "pick", "place", ")")],
        (("s(", "up", "down", ")"), ("f(", "task_done?", "pick", ")"), ("down",), ("s(", "pick", "place", ")")),
    ],
    ids=["foreign-token", "two-roots", "fitness-longer", "list-tree", "tuple-population"],
)
def test_populations_the_compiled_code_does_not_handle_go_to_the_python_definition(
    population: list[tuple[str, ...]],
) -> None:
    python, fast = both(make_config({"population": 4}), VOCABULARIES["scenario1"])
    fitness = [0.0, -1.0, -2.0, -3.0]
    assert outcome(fast, population, fitness) == outcome(python, population, fitness)


def test_the_compiled_tournament_draws_and_picks_like_the_python_one() -> None:
    rng = random.Random(2)
    for _ in range(2000):
        count = rng.randint(1, 90)
        fitness = [float(rng.randint(-3, 3)) for _ in range(count)]
        winners = rng.randint(1, count)
        state = rng.getrandbits(64)
        python_rng, fast_rng = RandomStream(state), RandomStream(state)
        assert compiled.tournament(fitness, winners, fast_rng) == tournament(fitness, winners, python_rng)
        assert fast_rng.state == python_rng.state
    with pytest.raises(ValueError, match="cannot pick 4 winners from 3 entrants"):
        compiled.tournament([1.0, 2.0, 3.0], 4, RandomStream(0))


@pytest.mark.parametrize("reevaluate", [True, False])
def test_compiled_cache_requests_draw_and_schedule_like_the_python_loop(reevaluate: bool) -> None:
    rng = random.Random(int(reevaluate))
    trees = [("s(", "up", action, ")") for action in pool("scenario1").vocabulary.actions] + [("down",), ("up",)]
    caches = [FitnessCache(lambda *_: ([], []), reevaluate, compiled=flag) for flag in (False, True)]
    streams = [RandomStream(11), RandomStream(11)]
    for _ in range(300):
        genomes = [rng.choice(trees) for _ in range(rng.randint(0, 12))]
        for cache, stream in zip(caches, streams, strict=True):
            cache.request_all(genomes, stream)
        python, fast = caches
        assert (fast.counts, fast.sums, fast._pending, streams[1].state) == (
            python.counts,
            python.sums,
            python._pending,
            streams[0].state,
        )
        if rng.random() < 0.3:
            for cache in caches:
                cache._pending.clear()
    highest = max(caches[0].counts.values())
    assert highest >= 2 if reevaluate else highest == 1


def test_compiled_range_requests_and_sums_are_the_python_ones_bit_for_bit() -> None:
    """Ranges asked for in any order, a genome asked again before scoring, values whose sum
    depends on the order of the additions: the compiled cache ends with the same floats."""
    rng = random.Random(7)
    trees = [("s(", "up", action, ")") for action in pool("scenario1").vocabulary.actions] + [("down",), ("up",)]

    def scorer(genomes, episodes):
        return [
            0.1 * len(genome) + 1e-3 * episode + 1e12 * (episode % 3)
            for genome, episode in zip(genomes, episodes, strict=True)
        ], [True] * len(genomes)

    caches = [FitnessCache(scorer, reevaluate=True, compiled=flag) for flag in (False, True)]
    for _ in range(200):
        for _ in range(rng.randint(0, 4)):
            genomes = [rng.choice(trees) for _ in range(rng.randint(0, 6))]
            evaluations = rng.randint(1, 40)
            if rng.random() < 0.3:
                stream_state = rng.getrandbits(64)
                for cache in caches:
                    cache.request_all(genomes[:2], RandomStream(stream_state))
            for cache in caches:
                cache.request_up_to(genomes, evaluations)
        python, fast = caches
        assert fast._ranges == python._ranges and fast._pending == python._pending
        for cache in caches:
            cache.resolve()
        assert (fast.counts, fast.sums, fast.squares, fast.episodes) == (
            python.counts,
            python.sums,
            python.squares,
            python.episodes,
        )
    assert max(caches[0].counts.values()) >= 30


def test_make_variation_prefers_the_compiled_one_unless_told(monkeypatch: pytest.MonkeyPatch) -> None:
    config = make_config({})
    vocabulary = pool("scenario1").vocabulary
    monkeypatch.delenv(VARIATION_ENV, raising=False)
    assert isinstance(make_variation(config, vocabulary.conditions, vocabulary.actions), CompiledVariation)
    python = make_variation(config, vocabulary.conditions, vocabulary.actions, compiled=False)
    assert isinstance(python, PythonVariation)
    assert make_tournament() is compiled.tournament
    monkeypatch.setenv(VARIATION_ENV, "python")
    assert isinstance(make_variation(config, vocabulary.conditions, vocabulary.actions), PythonVariation)
    assert make_tournament() is tournament
    assert make_tournament(compiled=True) is compiled.tournament


def test_without_the_extension_the_python_definition_is_used(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(VARIATION_ENV, raising=False)
    monkeypatch.setattr(gp_compiled, "_registered", None)  # as when evobt.fast.variation failed to import
    config = make_config({})
    vocabulary = pool("scenario1").vocabulary
    assert isinstance(make_variation(config, vocabulary.conditions, vocabulary.actions), PythonVariation)
    assert make_tournament() is tournament
    with pytest.raises(ImportError):
        make_variation(config, vocabulary.conditions, vocabulary.actions, compiled=True)


def test_a_fresh_process_that_imports_only_the_gp_gets_the_compiled_loops() -> None:
    """evobt.gp never imports evobt.fast; ``import evobt``, run first, registers them."""
    probe = "from evobt.gp.compiled import compiled_module; print(compiled_module().__name__)"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "evobt.fast.variation"


def test_a_build_from_other_source_is_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    compiled._check_build()
    monkeypatch.setattr(compiled._c, "SOURCE_SHA256", "0" * 64)
    with pytest.raises(ImportError, match="older source"):
        compiled._check_build()


@pytest.mark.parametrize("faults", ["stoch3", "deterministic"])
def test_a_learning_run_is_the_same_with_either_variation(
    faults: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    config = make_config({"faults": faults, "generations": 200, "seed": 6, "final_episodes": 20, "tidy_episodes": 300})
    monkeypatch.setenv(VARIATION_ENV, "python")
    learn(config, tmp_path / "python", quiet=True)
    monkeypatch.delenv(VARIATION_ENV)
    learn(config, tmp_path / "compiled", quiet=True)
    assert log_without_wall(tmp_path / "compiled") == log_without_wall(tmp_path / "python")
    assert json.loads((tmp_path / "compiled" / "best.json").read_text()) == json.loads(
        (tmp_path / "python" / "best.json").read_text()
    )
    assert len(log_without_wall(tmp_path / "python")) == 201
