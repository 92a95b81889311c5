"""The races of the racing search: how many episodes a tree has earned, how trees are
ranked on them, and the hall of fame of the trees that have run far enough to trust.

A new tree starts on ``race_start`` episodes and earns ``race_step`` more each generation
it survives, up to ``race_max``; where nothing fails one episode says it all and there is
no race. A tree is *settled* once it has run a quarter of its race: only settled trees
count as an island's best or enter the hall of fame, so a newcomer's lucky start does
not. The stopping rule's record (:mod:`evobt.gp.racing.stopping`) takes only trees that
have run the whole race. With ``race_paired``, means are read through a reference tree
(:mod:`evobt.gp.racing.pairing`).
"""

from __future__ import annotations

import math
import statistics

from evobt.genome.tokens import Tree
from evobt.gp.cache import FitnessCache
from evobt.gp.config import LearnConfig
from evobt.gp.paper.selection import elites
from evobt.gp.racing.islands import Archipelago, Island
from evobt.gp.racing.pairing import Baseline

ISLAND_TOP = 3
"""How many of each island's best trees join the hall of fame's candidates."""


class Races:
    """The race lengths of one configuration, and the rankings read from them."""

    def __init__(self, config: LearnConfig) -> None:
        noisy = config.reevaluates
        self.start_count = config.race_start if noisy else 1
        self.step_count = config.race_step if noisy else 0
        self.max_count = config.race_max if noisy else 1
        self.settled_count = max(self.start_count, self.max_count // 4)
        self.hall_size = config.select_candidates
        self.paired = config.race_paired and noisy
        self.baseline: Baseline | None = None

    def means(self, trees: list[Tree], cache: FitnessCache) -> list[float]:
        """Each tree's mean, read through the reference where races are paired: lowered by
        how much easier the reference found its first episodes, never raised."""
        return self._read_through(trees, cache.fitness_of(trees), cache)

    def _read_through(self, trees: list[Tree], means: list[float], cache: FitnessCache) -> list[float]:
        """``means`` of ``trees``, corrected by the reference (as they are where there is none)."""
        baseline = self.baseline
        if baseline is None:
            return means
        counts = cache.counts
        return [mean - max(0.0, baseline.offset(counts[tree])) for tree, mean in zip(trees, means, strict=True)]

    def follow_leader(self, world: Archipelago, cache: FitnessCache) -> None:
        """Where races are paired, make the hall's leader the reference (played on the whole
        race); before any tree has settled, the best member of generation 0 (so that a search
        whose newcomers always win, and in which no tree settles, is paired too)."""
        if not self.paired:
            return
        if world.hall:
            leader = world.hall[0]
        elif self.baseline is None:
            members = [tree for island in world.islands for tree in island.trees]
            leader = members[elites(cache.fitness_of(members), 1)[0]]
        else:
            return
        if self.baseline is None or self.baseline.tree != leader:
            self.baseline = Baseline(leader, cache.episode_values(leader, self.max_count))

    def run_on(self, world: Archipelago, cache: FitnessCache) -> None:
        """Every member of every island earns its next ``race_step`` episodes (scored in one
        batch), and the islands' selection scores follow."""
        for island in world.islands:
            for tree in island.trees:
                cache.request_up_to((tree,), min(self.max_count, cache.counts[tree] + self.step_count))
        cache.resolve()
        for island in world.islands:
            island.fitness = self.scores(island.trees, cache)

    def scores(self, trees: list[Tree], cache: FitnessCache) -> list[float]:
        """Selection scores: each mean less one standard error, the spread pooled over ``trees``.

        A tree's own spread says little after a few episodes (five completed episodes
        look certain), so the pooled one is used: a newcomer must beat a settled tree by
        more than its luck could explain, and every tree gains as its race goes on.
        """
        raw = cache.fitness_of(trees)
        if not self.step_count:
            return raw
        means = self._read_through(trees, raw, cache)
        variances = []
        for tree, mean in zip(trees, raw, strict=True):
            count = cache.counts[tree]
            if count >= 2:
                variances.append(max(0.0, (cache.squares[tree] - count * mean * mean) / (count - 1)))
        spread = math.sqrt(statistics.fmean(variances)) if variances else 0.0
        return [mean - spread / math.sqrt(cache.counts[tree]) for tree, mean in zip(trees, means, strict=True)]

    def settled_best(self, island: Island, cache: FitnessCache) -> float:
        """The best mean among settled members, ``-inf`` if none."""
        settled = [tree for tree in island.trees if cache.counts[tree] >= self.settled_count]
        return max(self.means(settled, cache), default=-math.inf)

    def update_hall(self, world: Archipelago, cache: FitnessCache) -> None:
        """Keep the best distinct settled trees seen so far (by their current mean)."""
        entrants = list(world.hall)
        for island in world.islands:
            for index in elites(island.fitness, ISLAND_TOP):
                tree = island.trees[index]
                if cache.counts[tree] >= self.settled_count and tree not in entrants:
                    entrants.append(tree)
        ranked = elites(self.means(entrants, cache), self.hall_size)
        world.hall = [entrants[index] for index in ranked]

    def offer_record(self, world: Archipelago, cache: FitnessCache, generation: int) -> None:
        """Offer the stopping rule's record every hall tree that has run its whole race."""
        for tree in world.hall:
            if cache.counts[tree] >= self.max_count:
                low, high = cache.interval(tree)
                world.record.offer(cache.fitness(tree), (high - low) / 2, cache.episodes, generation)

    @staticmethod
    def candidates(world: Archipelago) -> list[Tree]:
        """The hall of fame, then the best few of each island, without repeats."""
        chosen = list(world.hall)
        for island in world.islands:
            for index in elites(island.fitness, ISLAND_TOP):
                if island.trees[index] not in chosen:
                    chosen.append(island.trees[index])
        return chosen
