"""The generation loop of the paper's GP (section III-A, Table I).

Each generation: the population's fitness is refreshed (stochastic re-evaluation),
crossover parents and mutation parents are chosen by tournament, crossover pairs up
the parents at random and swaps subtrees (``crossover_rounds`` times per parent set,
two offspring per pair), every mutation parent gives ``mutation_offspring`` mutants,
offspring that copy an existing individual (a parent or an earlier offspring of the
same generation) are refused, so a population never holds two copies of one genome (in
runs without re-evaluation, with ``fresh_offspring``, every genome scored before is
refused too: re-creating it would bring no information); all new evaluations are scored
in one batch, then the elites and a tournament over parents and offspring make the next
population. The loop knows trees and numbers only, never what a robot is.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass, field

from evobt.genome.tokens import Tree, tree_length
from evobt.gp.cache import BatchScorer, FitnessCache
from evobt.gp.config import LearnConfig
from evobt.gp.operators import ADD, CHANGE, DELETE, Operators
from evobt.gp.selection import elites, tournament
from evobt.rng import RandomStream, mix64

MAX_ATTEMPTS = 100
GP_STREAM_SALT = 0x6E0_6E0


class _SeenOrPresent:
    """The genomes an offspring may not be: the present ones and every one scored before."""

    def __init__(self, present: set[Tree], scored: dict[Tree, int]) -> None:
        self.present = present
        self.scored = scored

    def __contains__(self, tree: object) -> bool:
        return tree in self.present or tree in self.scored

    def add(self, tree: Tree) -> None:
        self.present.add(tree)

    def update(self, trees: tuple[Tree, ...]) -> None:
        self.present.update(trees)


Refused = set[Tree] | _SeenOrPresent


@dataclass(frozen=True)
class GenerationRecord:
    """One row of ``log.csv``."""

    generation: int
    episodes: int
    best_fitness: float
    mean_fitness: float
    best_length: int
    wall_s: float = field(compare=False)


@dataclass
class EvolutionState:
    """Everything needed to continue a run exactly where it stopped."""

    generation: int
    population: list[Tree]
    fitness: list[float]
    rng: RandomStream
    cache: FitnessCache
    records: list[GenerationRecord]

    def best(self) -> tuple[Tree, float]:
        (index,) = elites(self.fitness, 1)
        return self.population[index], self.fitness[index]


class Evolution:
    """Runs the GP of one configuration with one batch scorer."""

    def __init__(self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...], scorer: BatchScorer):
        self.config = config
        self.scorer = scorer
        self.conditions = conditions
        self.actions = actions
        self._change_below = config.p_change
        self._add_below = config.p_change + config.p_add

    def operators(self, rng: RandomStream) -> Operators:
        return Operators(
            self.conditions,
            self.actions,
            rng,
            control_probability=self.config.control_probability,
            condition_probability=self.config.condition_probability,
        )

    def start(self, clock: Callable[[], float]) -> EvolutionState:
        """Generation 0: distinct random trees of the initial length, each scored once."""
        rng = RandomStream(mix64(self.config.seed ^ GP_STREAM_SALT))
        ops = self.operators(rng)
        population: list[Tree] = []
        seen: set[Tree] = set()
        for _ in range(self.config.population):
            for _ in range(MAX_ATTEMPTS):
                tree = ops.random_tree(self.config.initial_length)
                if tree not in seen:
                    break
            seen.add(tree)
            population.append(tree)
        cache = FitnessCache(self.scorer, self.config.reevaluates)
        for tree in population:
            cache.request(tree, rng)
        cache.resolve()
        fitness = [cache.fitness(tree) for tree in population]
        state = EvolutionState(0, population, fitness, rng, cache, [])
        state.records.append(self._record(state, clock()))
        return state

    def finished(self, state: EvolutionState) -> bool:
        budget = self.config.episode_budget
        return state.generation >= self.config.generations - 1 or (budget > 0 and state.cache.episodes >= budget)

    def step(self, state: EvolutionState, clock: Callable[[], float]) -> None:
        """Advance ``state`` by one generation."""
        config = self.config
        rng = state.rng
        cache = state.cache
        ops = self.operators(rng)
        population = state.population
        if state.generation >= 1 and config.reevaluates:
            for tree in population:
                cache.request(tree, rng)
            cache.resolve()
            state.fitness = [cache.fitness(tree) for tree in population]
        fitness = state.fitness
        existing: Refused = set(population)
        if config.fresh_offspring and not config.reevaluates:
            existing = _SeenOrPresent(existing, cache.counts)

        crossover_children = self._crossover(population, fitness, ops, rng, existing)
        mutation_children = self._mutate(population, fitness, ops, rng, existing)
        offspring = crossover_children + mutation_children
        for tree in offspring:
            cache.request(tree, rng)
        cache.resolve()

        selectable = population + offspring
        selectable_fitness = fitness + [cache.fitness(tree) for tree in offspring]
        chosen = elites(selectable_fitness, config.n_elites)
        rest = [index for index in range(len(selectable)) if index not in set(chosen)]
        winners = tournament([selectable_fitness[index] for index in rest], config.population - len(chosen), rng)
        chosen += [rest[index] for index in winners]
        state.population = [selectable[index] for index in chosen]
        state.fitness = [selectable_fitness[index] for index in chosen]
        state.generation += 1
        state.records.append(self._record(state, clock()))

    def _crossover(
        self, population: list[Tree], fitness: list[float], ops: Operators, rng: RandomStream, existing: Refused
    ) -> list[Tree]:
        count = self.config.crossover_parents
        if count < 2:
            return []
        parents = tournament(fitness, count, rng)
        children: list[Tree] = []
        for _ in range(self.config.crossover_rounds):
            unused = list(parents)
            attempts = 0
            while len(unused) >= 2 and attempts < MAX_ATTEMPTS:
                first, second = rng.two_distinct(len(unused))
                pair = ops.crossover(population[unused[first]], population[unused[second]])
                if pair is None or pair[0] in existing or pair[1] in existing or pair[0] == pair[1]:
                    attempts += 1
                    continue
                children.extend(pair)
                existing.update(pair)
                for position in sorted((first, second), reverse=True):
                    unused.pop(position)
                attempts = 0
        return children

    def _mutate(
        self, population: list[Tree], fitness: list[float], ops: Operators, rng: RandomStream, existing: Refused
    ) -> list[Tree]:
        count = self.config.mutation_parents
        if count < 1:
            return []
        parents = tournament(fitness, count, rng)
        children: list[Tree] = []
        for parent in parents:
            for _ in range(self.config.mutation_offspring):
                for _ in range(MAX_ATTEMPTS):
                    kind = self._mutation_kind(rng.random())
                    child = ops.mutate(population[parent], kind)
                    if child is not None and child not in existing:
                        children.append(child)
                        existing.add(child)
                        break
        return children

    def _mutation_kind(self, draw: float) -> str:
        if draw < self._change_below:
            return CHANGE
        return ADD if draw < self._add_below else DELETE

    def _record(self, state: EvolutionState, wall_s: float) -> GenerationRecord:
        best_tree, best_fitness = state.best()
        return GenerationRecord(
            state.generation,
            state.cache.episodes,
            best_fitness,
            statistics.fmean(state.fitness),
            tree_length(best_tree),
            wall_s,
        )
