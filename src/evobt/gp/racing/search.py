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
  With ``race_paired``, a tree's first episodes are also judged against the hall leader's
  on the same ones (:mod:`evobt.gp.racing.pairing`): a newcomer's few episodes may all be
  easy ones.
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
from evobt.gp.racing.islands import Archipelago, Island, gains, migrate, select_survivors
from evobt.gp.racing.newcomers import make_newcomers
from evobt.gp.racing.pairing import Baseline
from evobt.gp.racing.races import Races
from evobt.gp.racing.stopping import Record
from evobt.gp.search import Clock, Conclusion, GenerationRecord, SearchState, reached_end, stop_reason
from evobt.rng import RandomStream, mix64

RACING_STREAM_SALT = 0x7AC1_0C5E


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
        self.races = Races(config)
        self.variation = make_variation(config, conditions, actions)
        self.newcomers = make_newcomers(config, conditions, actions)
        self.tournament = make_tournament()
        self.operators = make_operators(config, conditions, actions, RandomStream(0))
        self.final_choice = FinalChoice(
            config, scorer, self.operators.checker, conditions, actions, config.reevaluates
        )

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
            island.fitness = self.races.scores(island.trees, cache)
            island.best = self.races.settled_best(island, cache)
        state = SearchState(0, rng, cache, [], islands[0].trees[0], 0.0, Archipelago(islands, [], 0))
        self._update_hall(state)
        self.races.follow_leader(state.extra, cache)
        self._update_stopping_record(state)
        self._record(state, clock())
        return state

    def step(self, state: SearchState, clock: Clock) -> None:
        config = self.config
        rng = state.rng
        cache = state.cache
        world: Archipelago = state.extra
        races = self.races
        if races.step_count:
            races.run_on(world, cache)
        broods = []
        for island in world.islands:
            crossover_children, mutation_children = self.variation.offspring(
                island.trees, island.fitness, rng, cache.scored
            )
            brood = crossover_children + mutation_children
            brood += self._grafts(island, brood, rng, cache)
            cache.request_up_to(brood, races.start_count)
            broods.append(brood)
        cache.resolve()
        for island, brood in zip(world.islands, broods, strict=True):
            select_survivors(
                island, brood, races.scores(brood, cache), config.population, config.n_elites, self.tournament, rng
            )
        state.generation += 1
        generation = state.generation
        if config.migrate_every and len(world.islands) > 1 and generation % config.migrate_every == 0:
            migrate(world)
        leader = max(range(len(world.islands)), key=lambda index: world.islands[index].best)
        for index, island in enumerate(world.islands):
            settled = races.settled_best(island, cache)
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
        races.follow_leader(world, cache)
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
        if not self.races.step_count:
            return False
        world: Archipelago = state.extra
        config = self.config
        return world.record.stalled(
            state.cache.episodes, state.generation, config.stop_patience, config.stop_min_generations
        )

    def _update_stopping_record(self, state: SearchState) -> None:
        if self.config.stop_patience:
            self.races.offer_record(state.extra, state.cache, state.generation)

    def _random_trees(self, rng: RandomStream, cache: FitnessCache, initial: Sequence[Tree] = ()) -> list[Tree]:
        """``initial``, then distinct random trees never scored before up to the population
        size, each scheduled for its first race."""
        config = self.config
        trees = self.newcomers.random_trees(initial, config.population, config.initial_length, rng, cache.scored)
        cache.request_up_to(trees, self.races.start_count)
        return trees

    def _grafts(self, island: Island, brood: list[Tree], rng: RandomStream, cache: FitnessCache) -> list[Tree]:
        """``grafts`` offspring of tournament-chosen parents, never a genome present or scored."""
        count = min(self.config.grafts, len(island.trees))
        return self.newcomers.grafts(island.trees, island.fitness, count, brood, rng, cache.scored)

    def _restart(self, island: Island, rng: RandomStream, cache: FitnessCache, generation: int) -> None:
        island.trees = self._random_trees(rng, cache)
        cache.resolve()
        island.fitness = self.races.scores(island.trees, cache)
        island.best = self.races.settled_best(island, cache)
        island.improved = generation

    def _update_hall(self, state: SearchState) -> None:
        self.races.update_hall(state.extra, state.cache)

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
        return self.races.candidates(state.extra)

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
        if self.races.baseline is not None:
            saved["baseline"] = self.races.baseline.to_dict()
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
        self.races.baseline = Baseline.from_dict(data.get("baseline"))
        state = SearchState(generation, rng, cache, [], world.islands[0].trees[0], 0.0, world)
        self._record(state, 0.0)
        state.records.clear()
        return state
