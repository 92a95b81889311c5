"""The racing search: islands of the paper's GP whose members race for episodes, then an
honest final choice.

Why each part:

- *Races.* Where actions fail, one episode says little about a tree. A new tree is scored
  on ``race_start`` episodes; every generation it survives earns it ``race_step`` more,
  up to ``race_max``. Parents and survivors are chosen by the mean less one standard
  error (the spread pooled over the population), so a newcomer must beat a tree with a
  long record by more than its luck explains; lucky trees fall back as their episodes
  grow, while the trees that stay on top have long, reliable records. The ``n``-th episode of every tree
  is the same episode (common random numbers), so trees are compared on the same luck.
- *Islands.* ``islands`` populations evolve apart (the paper's offspring rules and
  selection on each); every ``migrate_every`` generations each island sends its best
  tree to the next one. Separate populations keep different partial solutions alive.
- *Grafts.* Besides the paper's offspring, each island makes ``grafts`` offspring that
  gain a small random subtree in one step (:mod:`evobt.gp.racing.grafting`): branches that the
  paper's one-node mutations only reach through steps that do not pay.
- *Restarts.* An island whose best settled tree (one that has run a quarter of its race,
  ``race_max / 4`` episodes) has not improved by 1 % for ``restart_after`` generations,
  and holds no better newcomer still running its race, starts again from random trees:
  a plateau such as "cube picked but never carried" is left instead of polished. The
  leading island (the best settled best) never restarts, so the search's furthest line
  keeps evolving while the others look elsewhere.
- *A hall of fame* keeps the best distinct settled trees of the whole run, restarted
  islands included.
- *The final choice* (:mod:`evobt.gp.racing.final_choice`): the hall and the best of
  each island are scored on episodes that learning never used; the winner may be
  polished (:mod:`evobt.gp.racing.polish`) or simplified, then confirmed on further
  unseen episodes, and that estimate is what the run reports.

Where actions never fail (``deterministic``), one episode per tree is enough and races
are off. Like the paper's GP this module knows trees and numbers, never robots.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from evobt.genome.tokens import UP, Tree, tree_length
from evobt.gp.cache import BatchScorer, FitnessCache
from evobt.gp.config import LearnConfig
from evobt.gp.paper.selection import elites
from evobt.gp.paper.variation import make_operators, make_tournament, make_variation
from evobt.gp.racing.final_choice import FinalChoice
from evobt.gp.racing.islands import Archipelago, Island, gains
from evobt.gp.racing.newcomers import make_newcomers
from evobt.gp.racing.stopping import Record
from evobt.gp.search import Clock, Conclusion, GenerationRecord, SearchState, reached_end, stop_reason
from evobt.rng import RandomStream, mix64

RACING_STREAM_SALT = 0x7AC1_0C5E
ISLAND_TOP = 3
"""How many of each island's best trees join the hall of fame's candidates."""


class RacingSearch:
    """Runs the racing search of one configuration with one batch scorer."""

    name = "racing"

    def __init__(
        self, config: LearnConfig, conditions: tuple[str, ...], actions: tuple[str, ...], scorer: BatchScorer
    ) -> None:
        self.config = config
        self.scorer = scorer
        self.conditions = conditions
        self.actions = actions
        noisy = config.reevaluates
        self.start_count = config.race_start if noisy else 1
        self.step_count = config.race_step if noisy else 0
        self.max_count = config.race_max if noisy else 1
        self.settled_count = max(self.start_count, self.max_count // 4)
        self.variation = make_variation(config, conditions, actions)
        self.newcomers = make_newcomers(config, conditions, actions)
        self.tournament = make_tournament()
        self.operators = make_operators(config, conditions, actions, RandomStream(0))
        self.final_choice = FinalChoice(config, scorer, self.operators.checker, conditions, actions, noisy)

    # ----- generations -----

    def start(self, clock: Clock) -> SearchState:
        """Generation 0: every island holds the configuration's initial trees and distinct
        random trees up to the population size, all raced from the start.

        Each island gets all the initial trees, so every line of search starts from them;
        restarts (:meth:`_restart`) draw random trees only, so an island that gave up on a
        plateau does not go back to the start it left.
        """
        rng = RandomStream(mix64(self.config.seed ^ RACING_STREAM_SALT))
        cache = FitnessCache(self.scorer, reevaluate=False)
        initial = self.config.initial_genomes
        islands = [
            Island(self._random_trees(rng, cache, initial), [], -math.inf, 0) for _ in range(self.config.islands)
        ]
        cache.resolve()
        for island in islands:
            island.fitness = self._scores(island.trees, cache)
            island.best = self._settled_best(island, cache)
        state = SearchState(0, rng, cache, [], islands[0].trees[0], 0.0, Archipelago(islands, [], 0))
        self._update_hall(state)
        self._update_stopping_record(state)
        self._record(state, clock())
        return state

    def step(self, state: SearchState, clock: Clock) -> None:
        config = self.config
        rng = state.rng
        cache = state.cache
        world: Archipelago = state.extra
        if self.step_count:
            for island in world.islands:
                for tree in island.trees:
                    cache.request_up_to((tree,), min(self.max_count, cache.counts[tree] + self.step_count))
            cache.resolve()
            for island in world.islands:
                island.fitness = self._scores(island.trees, cache)
        broods = []
        for island in world.islands:
            crossover_children, mutation_children = self.variation.offspring(
                island.trees, island.fitness, rng, cache.scored
            )
            brood = crossover_children + mutation_children
            brood += self._grafts(island, brood, rng, cache)
            cache.request_up_to(brood, self.start_count)
            broods.append(brood)
        cache.resolve()
        for island, brood in zip(world.islands, broods, strict=True):
            self._select(island, brood, self._scores(brood, cache), rng)
        state.generation += 1
        generation = state.generation
        if config.migrate_every and len(world.islands) > 1 and generation % config.migrate_every == 0:
            self._migrate(world)
        leader = max(range(len(world.islands)), key=lambda index: world.islands[index].best)
        for index, island in enumerate(world.islands):
            settled = self._settled_best(island, cache)
            if gains(settled, island.best):
                island.best, island.improved = settled, generation
            elif (
                config.restart_after
                and index != leader
                and generation - island.improved >= config.restart_after
                and not gains(max(island.fitness), island.best)  # no newcomer still running its race
            ):
                self._restart(island, rng, cache, generation)
                world.restarts += 1
        self._update_hall(state)
        self._update_stopping_record(state)
        self._record(state, clock())

    def finished(self, state: SearchState) -> bool:
        return reached_end(self.config, state) or self._stalled(state)

    def stop_reason(self, state: SearchState) -> str:
        if not reached_end(self.config, state) and self._stalled(state):
            return "best tree settled"
        return stop_reason(self.config, state)

    def _stalled(self, state: SearchState) -> bool:
        """The stopping rule (:mod:`evobt.gp.racing.stopping`), where actions can fail."""
        if not self.step_count:
            return False
        world: Archipelago = state.extra
        config = self.config
        return world.record.stalled(
            state.cache.episodes, state.generation, config.stop_patience, config.stop_min_generations
        )

    def _update_stopping_record(self, state: SearchState) -> None:
        """Offer the stopping rule's record every hall tree that has run its whole race."""
        if not self.config.stop_patience:
            return
        world: Archipelago = state.extra
        cache = state.cache
        for tree in world.hall:
            if cache.counts[tree] >= self.max_count:
                low, high = cache.interval(tree)
                world.record.offer(cache.fitness(tree), (high - low) / 2, cache.episodes, state.generation)

    def _random_trees(self, rng: RandomStream, cache: FitnessCache, initial: Sequence[Tree] = ()) -> list[Tree]:
        """``initial``, then distinct random trees never scored before up to the population
        size, each scheduled for its first race."""
        config = self.config
        trees = self.newcomers.random_trees(initial, config.population, config.initial_length, rng, cache.scored)
        cache.request_up_to(trees, self.start_count)
        return trees

    def _grafts(self, island: Island, brood: list[Tree], rng: RandomStream, cache: FitnessCache) -> list[Tree]:
        """``grafts`` offspring of tournament-chosen parents, never a genome present or scored."""
        count = min(self.config.grafts, len(island.trees))
        return self.newcomers.grafts(island.trees, island.fitness, count, brood, rng, cache.scored)

    def _select(self, island: Island, brood: list[Tree], brood_fitness: list[float], rng: RandomStream) -> None:
        """The paper's survivor rule: elites, then a tournament over parents and offspring."""
        selectable = island.trees + brood
        selectable_fitness = island.fitness + brood_fitness
        chosen = elites(selectable_fitness, self.config.n_elites)
        elite = set(chosen)
        rest = [index for index in range(len(selectable)) if index not in elite]
        winners = self.tournament(
            [selectable_fitness[index] for index in rest], self.config.population - len(chosen), rng
        )
        chosen += [rest[index] for index in winners]
        island.trees = [selectable[index] for index in chosen]
        island.fitness = [selectable_fitness[index] for index in chosen]

    def _migrate(self, world: Archipelago) -> None:
        """Each island's best replaces the worst member of the next island (if not there)."""
        bests = [island.trees[elites(island.fitness, 1)[0]] for island in world.islands]
        fitness = [max(island.fitness) for island in world.islands]
        for source, (tree, value) in enumerate(zip(bests, fitness, strict=True)):
            target = world.islands[(source + 1) % len(world.islands)]
            if tree in target.trees:
                continue
            worst = min(range(len(target.fitness)), key=target.fitness.__getitem__)
            target.trees[worst] = tree
            target.fitness[worst] = value

    def _restart(self, island: Island, rng: RandomStream, cache: FitnessCache, generation: int) -> None:
        island.trees = self._random_trees(rng, cache)
        cache.resolve()
        island.fitness = self._scores(island.trees, cache)
        island.best = self._settled_best(island, cache)
        island.improved = generation

    def _settled_best(self, island: Island, cache: FitnessCache) -> float:
        """The best mean among settled members (a quarter of the race run), ``-inf`` if none."""
        return max(
            (cache.fitness(tree) for tree in island.trees if cache.counts[tree] >= self.settled_count),
            default=-math.inf,
        )

    def _scores(self, trees: list[Tree], cache: FitnessCache) -> list[float]:
        """Selection scores: each mean less one standard error, the spread pooled over ``trees``.

        A tree's own spread says little after a few episodes (five completed episodes
        look certain), so the pooled one is used: a newcomer must beat a settled tree by
        more than its luck could explain, and every tree gains as its race goes on.
        """
        means = cache.fitness_of(trees)
        if not self.step_count:
            return means
        variances = []
        for tree, mean in zip(trees, means, strict=True):
            count = cache.counts[tree]
            if count >= 2:
                variances.append(max(0.0, (cache.squares[tree] - count * mean * mean) / (count - 1)))
        spread = math.sqrt(statistics.fmean(variances)) if variances else 0.0
        return [mean - spread / math.sqrt(cache.counts[tree]) for tree, mean in zip(trees, means, strict=True)]

    def _update_hall(self, state: SearchState) -> None:
        """Keep the best distinct settled trees seen so far (by their current mean)."""
        world: Archipelago = state.extra
        cache = state.cache
        entrants = list(world.hall)
        for island in world.islands:
            for index in elites(island.fitness, ISLAND_TOP):
                tree = island.trees[index]
                if cache.counts[tree] >= self.settled_count and tree not in entrants:
                    entrants.append(tree)
        ranked = elites(cache.fitness_of(entrants), self.config.select_candidates)
        world.hall = [entrants[index] for index in ranked]

    def _record(self, state: SearchState, wall_s: float) -> None:
        world: Archipelago = state.extra
        cache = state.cache
        if world.hall:
            best = world.hall[0]
        else:
            members = [tree for island in world.islands for tree in island.trees]
            best = members[elites(cache.fitness_of(members), 1)[0]]
        state.best_tree, state.best_fitness = best, cache.fitness(best)
        everyone = cache.fitness_of([tree for island in world.islands for tree in island.trees])
        state.records.append(
            GenerationRecord(
                state.generation, cache.episodes, state.best_fitness, statistics.fmean(everyone),
                tree_length(best), wall_s,
            )
        )

    # ----- the final choice -----

    def candidates(self, state: SearchState) -> list[Tree]:
        """The hall of fame, then the best few of each island, without repeats."""
        world: Archipelago = state.extra
        chosen = list(world.hall)
        for island in world.islands:
            for index in elites(island.fitness, ISLAND_TOP):
                if island.trees[index] not in chosen:
                    chosen.append(island.trees[index])
        return chosen

    def conclude(
        self,
        state: SearchState,
        report: Callable[[str], None] | None = None,
        out_of_time: Callable[[], bool] = lambda: False,
    ) -> Conclusion:
        """The final choice (:mod:`evobt.gp.racing.final_choice`) among :meth:`candidates`."""
        return self.final_choice.conclude(self.candidates(state), state.cache.episodes, report, out_of_time)

    def describe(self, state: SearchState) -> str:
        world: Archipelago = state.extra
        low, high = state.cache.interval(state.best_tree)
        count = state.cache.counts[state.best_tree]
        text = (
            f"evolving {len(world.islands)} islands ({world.restarts} restarts)  best {state.best_fitness:.2f} "
            f"[{low:.2f}, {high:.2f}] on {count} ep"
        )
        record, config = world.record, self.config
        if config.stop_patience and record.mean > -math.inf:
            until = record.stands_until(config.stop_patience, config.stop_min_generations)
            text += f"  settled unless beaten by {until}"
        return text

    # ----- checkpoints -----

    def save(self, state: SearchState) -> dict[str, Any]:
        world: Archipelago = state.extra
        saved = {
            "islands": [island.to_dict() for island in world.islands],
            "hall": [list(tree) for tree in world.hall],
            "restarts": world.restarts,
        }
        if self.config.stop_patience:
            saved["record"] = world.record.to_dict()
        return saved

    def live_trees(self, state: SearchState) -> list[Tree]:
        world: Archipelago = state.extra
        return [tree for island in world.islands for tree in island.trees] + world.hall

    def may_return(self, genomes: Iterable[Tree]) -> list[Tree]:
        """Trees of the initial length: offspring and grafts are never genomes scored before,
        but a restart that draws no new random tree in ``MAX_ATTEMPTS`` keeps its last draw."""
        length = self.config.initial_length
        longest = 2 * length - 1  # every control node has a child, so at most length - 1 brackets
        return [tree for tree in genomes if len(tree) <= longest and len(tree) - tree.count(UP) == length]

    def load(self, data: dict[str, Any], generation: int, rng: RandomStream, cache: FitnessCache) -> SearchState:
        world = Archipelago(
            [Island.from_dict(item) for item in data["islands"]],
            [tuple(tree) for tree in data["hall"]],
            int(data["restarts"]),
            Record.from_dict(data.get("record")),
        )
        state = SearchState(generation, rng, cache, [], world.islands[0].trees[0], 0.0, world)
        self._record(state, 0.0)
        state.records.clear()
        return state
