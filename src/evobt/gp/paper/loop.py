"""The generation loop of the paper's GP (section III-A, Table I).

Each generation: the population's fitness is refreshed (stochastic re-evaluation), the
offspring are made (:mod:`evobt.gp.paper.variation`), all new evaluations are scored in one
batch, then the elites and a tournament over parents and offspring make the next
population. The loop knows trees and numbers only, never what a robot is.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any

from evobt.genome.tokens import Tree, tree_length
from evobt.gp.cache import BatchScorer, FitnessCache
from evobt.gp.config import LearnConfig
from evobt.gp.paper.selection import elites
from evobt.gp.paper.variation import MAX_ATTEMPTS, make_operators, make_tournament, make_variation
from evobt.gp.search import Clock, Conclusion, GenerationRecord, SearchState, reached_end, stop_reason
from evobt.rng import RandomStream, mix64

GP_STREAM_SALT = 0x6E0_6E0


@dataclass
class Population:
    """The paper GP's own state: one population and the fitness of each member."""

    trees: list[Tree]
    fitness: list[float]

    def best(self) -> tuple[Tree, float]:
        """The fittest member (the first of equals) and its fitness."""
        (index,) = elites(self.fitness, 1)
        return self.trees[index], self.fitness[index]


class Evolution:
    """Runs the paper's GP of one configuration with one batch scorer."""

    name = "paper-gp"

    def __init__(self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...], scorer: BatchScorer):
        self.config = config
        self.scorer = scorer
        self.conditions = conditions
        self.actions = actions
        self.variation = make_variation(config, conditions, actions)
        self.tournament = make_tournament()
        self.reevaluates = config.reevaluates
        self.refuses_scored = config.fresh_offspring

    def start(self, clock: Clock) -> SearchState:
        """Generation 0: the configuration's initial trees, then distinct random trees of
        the initial length up to the population size, each scored once."""
        rng = RandomStream(mix64(self.config.seed ^ GP_STREAM_SALT))
        ops = make_operators(self.config, self.conditions, self.actions, rng)
        population = self.config.initial_genomes
        seen = set(population)
        for _ in range(self.config.population - len(population)):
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
        state = SearchState(0, rng, cache, [], population[0], fitness[0], Population(population, fitness))
        self._record(state, clock())
        return state

    def finished(self, state: SearchState) -> bool:
        return reached_end(self.config, state)

    def stop_reason(self, state: SearchState) -> str:
        return stop_reason(self.config, state)

    def step(self, state: SearchState, clock: Clock) -> None:
        """Advance ``state`` by one generation."""
        config = self.config
        rng = state.rng
        cache = state.cache
        members: Population = state.extra
        population = members.trees
        if state.generation >= 1 and self.reevaluates:
            cache.request_all(population, rng)
            cache.resolve()
            members.fitness = cache.fitness_of(population)
        fitness = members.fitness
        scored = cache.scored if self.refuses_scored else None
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
        state.extra = Population(
            [selectable[index] for index in chosen], [selectable_fitness[index] for index in chosen]
        )
        state.generation += 1
        self._record(state, clock())

    def _record(self, state: SearchState, wall_s: float) -> None:
        members: Population = state.extra
        state.best_tree, state.best_fitness = members.best()
        state.records.append(
            GenerationRecord(
                state.generation,
                state.cache.episodes,
                state.best_fitness,
                statistics.fmean(members.fitness),
                tree_length(state.best_tree),
                wall_s,
            )
        )

    def conclude(
        self,
        state: SearchState,
        report: Callable[[str], None] | None = None,
        out_of_time: Callable[[], bool] = lambda: False,
    ) -> Conclusion:
        """The best of the last population, with its running mean (the paper's report)."""
        return Conclusion(state.best_tree, state.best_fitness, state.cache.evaluations(state.best_tree))

    def describe(self, state: SearchState) -> str:
        return f"best {state.best_fitness:.2f}"

    def save(self, state: SearchState) -> dict[str, Any]:
        members: Population = state.extra
        return {"population": [list(tree) for tree in members.trees], "fitness": members.fitness}

    def live_trees(self, state: SearchState) -> list[Tree]:
        members: Population = state.extra
        return list(members.trees)

    def may_return(self, genomes: Iterable[Tree]) -> list[Tree]:
        """None of them with ``fresh_offspring`` (offspring are never genomes scored before), else all."""
        return [] if self.refuses_scored else list(genomes)

    def load(self, data: dict[str, Any], generation: int, rng: RandomStream, cache: FitnessCache) -> SearchState:
        members = Population([tuple(tree) for tree in data["population"]], [float(v) for v in data["fitness"]])
        return SearchState(generation, rng, cache, [], *members.best(), members)
