"""The generation loop of the paper's GP (section III-A, Table I).

Each generation: the population's fitness is refreshed (stochastic re-evaluation), the
offspring are made (:mod:`evobt.gp.variation`), all new evaluations are scored in one
batch, then the elites and a tournament over parents and offspring make the next
population. The loop knows trees and numbers only, never what a robot is.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass, field

from evobt.genome.tokens import Tree, tree_length
from evobt.gp.cache import BatchScorer, FitnessCache
from evobt.gp.config import LearnConfig
from evobt.gp.selection import elites
from evobt.gp.variation import MAX_ATTEMPTS, make_operators, make_tournament, make_variation
from evobt.rng import RandomStream, mix64

GP_STREAM_SALT = 0x6E0_6E0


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
        self.variation = make_variation(config, conditions, actions)
        self.tournament = make_tournament()
        self.reevaluates = config.reevaluates
        self.refuses_scored = config.fresh_offspring

    def start(self, clock: Callable[[], float]) -> EvolutionState:
        """Generation 0: distinct random trees of the initial length, each scored once."""
        rng = RandomStream(mix64(self.config.seed ^ GP_STREAM_SALT))
        ops = make_operators(self.config, self.conditions, self.actions, rng)
        population: list[Tree] = []
        seen: set[Tree] = set()
        for _ in range(self.config.population):
            for _ in range(MAX_ATTEMPTS):
                tree = ops.random_tree(self.config.initial_length)
                if tree not in seen:
                    break
            seen.add(tree)
            population.append(tree)
        cache = FitnessCache(self.scorer, self.reevaluates)
        cache.request_all(population, rng)
        cache.resolve()
        fitness = cache.fitness_of(population)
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
        population = state.population
        if state.generation >= 1 and self.reevaluates:
            cache.request_all(population, rng)
            cache.resolve()
            state.fitness = cache.fitness_of(population)
        fitness = state.fitness
        scored = cache.counts if self.refuses_scored else None
        crossover_children, mutation_children = self.variation.offspring(population, fitness, rng, scored)
        offspring = crossover_children + mutation_children
        cache.request_all(offspring, rng)
        cache.resolve()

        selectable = population + offspring
        selectable_fitness = fitness + cache.fitness_of(offspring)
        chosen = elites(selectable_fitness, config.n_elites)
        elite = set(chosen)
        rest = [index for index in range(len(selectable)) if index not in elite]
        winners = self.tournament([selectable_fitness[index] for index in rest], config.population - len(chosen), rng)
        chosen += [rest[index] for index in winners]
        state.population = [selectable[index] for index in chosen]
        state.fitness = [selectable_fitness[index] for index in chosen]
        state.generation += 1
        state.records.append(self._record(state, clock()))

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
