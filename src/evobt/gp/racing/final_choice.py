"""The racing search's final choice: which tree a run reports, and on what evidence.

Picking the best of many noisy estimates favours luck, so the tree a run reports is
chosen and measured on episodes that learning never used:

1. *Selection*: the candidates (the hall of fame and the best of each island) on
   ``select_episodes`` common unseen episodes; the best mean wins.
2. *Polishing* (``polish_edits`` above 0): a local search from the winner, one edit at a
   time (:mod:`evobt.gp.racing.polish`).
3. *Simplification* (``simplify``): removals that do not lower the mean on the selection
   episodes, one at a time.
4. *Tidying* (``tidy_episodes`` above 0): edits that only take away, judged on that many
   common episodes of its own (:mod:`evobt.gp.racing.tidy`).
5. *Confirmation*: the chosen tree on ``confirm_episodes`` further unseen episodes; that
   mean, its 95 % interval and the success rate are the run's result.

Each stage scores on its own range of episode indices, so no stage reuses another's luck.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import replace

from evobt.genome.tokens import Tree, tree_length
from evobt.gp.cache import BatchScorer, on_common_episodes
from evobt.gp.config import LearnConfig
from evobt.gp.paper.selection import elites
from evobt.gp.racing.polish import polish
from evobt.gp.racing.simplify import removals
from evobt.gp.racing.tidy import tidy
from evobt.gp.search import Conclusion
from evobt.gp.structure import StructureChecker
from evobt.stats import mean_and_margin, wilson_interval

SELECT_BASE = 1 << 40
"""Episode indices of the final selection and simplification: never used in learning."""
CONFIRM_BASE = 1 << 41
"""Episode indices of the confirmation: used nowhere else."""
POLISH_BASE = 3 << 40
"""Episode indices of the polishing's screening: used nowhere else."""
POLISH_CHECK_BASE = 1 << 42
"""Episode indices of the polishing's checks: used nowhere else."""
TIDY_BASE = 5 << 40
"""Episode indices of tidying: used nowhere else."""


def confirmed_estimate(tree: Tree, scorer: BatchScorer, count: int) -> Conclusion:
    """``tree`` on the ``count`` confirmation episodes: the mean with its 95 % interval and
    the success rate with its Wilson interval, as a run reports them."""
    fitness, completed = scorer([tree] * count, [CONFIRM_BASE + k for k in range(count)])
    mean, half = mean_and_margin(list(fitness))
    successes = sum(completed)
    return Conclusion(
        tree, mean, count, interval=(mean - half, mean + half), success_rate=successes / count,
        success_interval=wilson_interval(successes, count),
    )


class FinalChoice:
    """Selection, polishing, simplification and confirmation for one configuration and scorer."""

    def __init__(
        self,
        config: LearnConfig,
        scorer: BatchScorer,
        checker: StructureChecker,
        conditions: tuple[str, ...],
        actions: tuple[str, ...],
        noisy: bool,
    ) -> None:
        self.config = config
        self.scorer = scorer
        self.checker = checker
        self.conditions = conditions
        self.actions = actions
        self.noisy = noisy

    def score_on(self, trees: Sequence[Tree], base: int, count: int) -> list[tuple[list[float], list[bool]]]:
        """Each tree on the same ``count`` episodes from index ``base``."""
        return on_common_episodes(self.scorer, trees, range(base, base + count))

    def _means(self, trees: Sequence[Tree], base: int, count: int) -> list[float]:
        return [math.fsum(values) / count for values, _ in self.score_on(trees, base, count)]

    def conclude(
        self,
        candidates: list[Tree],
        evolution_episodes: int,
        report: Callable[[str], None] | None = None,
        out_of_time: Callable[[], bool] = lambda: False,
    ) -> Conclusion:
        """The reported tree among ``candidates``; polishing may spend a share of
        ``evolution_episodes`` (the episodes the evolution spent), and starts no round
        once ``out_of_time()`` holds."""
        config = self.config
        count = config.select_episodes
        tell = report or (lambda text: None)
        tell(f"selecting: {len(candidates)} candidates on {count} unseen episodes")
        means = self._means(candidates, SELECT_BASE, count)
        spent = len(candidates) * count
        (winner,) = elites(means, 1)
        tree, mean = candidates[winner], means[winner]
        selected_length = tree_length(tree)
        edits = 0
        if config.polish_edits:
            tree, mean, edits, polish_spent = self._polish(tree, mean, evolution_episodes, tell, out_of_time)
            spent += polish_spent
        polished_fitness = mean
        if config.simplify:
            tree, mean, simplify_spent = self._simplify(tree, mean, tell)
            spent += simplify_spent
        tidy_edits = 0
        if config.tidy_episodes:
            tidied = tidy(
                tree,
                lambda trees, base, number: [values for values, _ in self.score_on(trees, base, number)],
                self.checker,
                base=TIDY_BASE,
                count=config.tidy_episodes if self.noisy else 1,
                tell=tell,
            )
            tree, tidy_edits = tidied.tree, tidied.edits
            spent += tidied.episodes
        confirm = config.confirm_episodes
        tell(f"confirming the chosen tree ({tree_length(tree)} nodes) on {confirm} further unseen episodes")
        confirmed = confirmed_estimate(tree, self.scorer, confirm)
        ranked = sorted(range(len(candidates)), key=lambda index: -means[index])
        return replace(
            confirmed,
            extra_episodes=spent + confirm,
            runners_up=tuple(candidates[index] for index in ranked if candidates[index] != tree),
            stages={
                "candidates": len(candidates),
                "selection_episodes": count,
                "selected_fitness": means[winner],
                "selected_length": selected_length,
                **({"polish_edits": edits, "polished_fitness": polished_fitness} if config.polish_edits else {}),
                "simplified_fitness": mean,
                **({"tidy_edits": tidy_edits} if config.tidy_episodes else {}),
                "length": tree_length(tree),
            },
        )

    def _polish(
        self,
        tree: Tree,
        mean: float,
        evolution_episodes: int,
        tell: Callable[[str], None],
        out_of_time: Callable[[], bool],
    ) -> tuple[Tree, float, int, int]:
        """The polished tree, its mean on the selection episodes, its edits and the episodes spent."""
        config = self.config
        tell(f"polishing the chosen tree ({tree_length(tree)} nodes)")
        polished = polish(
            tree,
            lambda trees, base, number: [values for values, _ in self.score_on(trees, base, number)],
            self.checker,
            self.conditions + self.actions,
            screen_base=POLISH_BASE,
            screen_count=config.polish_screen if self.noisy else 1,
            check_base=POLISH_CHECK_BASE,
            check_count=config.polish_check,
            shortlist=config.polish_shortlist,
            rounds=config.polish_edits,
            budget=int(config.polish_share * evolution_episodes),
            noisy=self.noisy,
            branches=(self.conditions, self.actions) if config.polish_branches else None,
            quick_count=config.polish_quick_screen,
            tell=tell,
            out_of_time=out_of_time,
        )
        if not polished.edits:
            return tree, mean, 0, polished.episodes
        count = config.select_episodes
        [mean] = self._means([polished.tree], SELECT_BASE, count)
        return polished.tree, mean, polished.edits, polished.episodes + count

    def _simplify(self, tree: Tree, mean: float, tell: Callable[[str], None]) -> tuple[Tree, float, int]:
        """Removals that keep the mean on the selection episodes, one at a time."""
        count = self.config.select_episodes
        spent = 0
        tell(f"simplifying the chosen tree ({tree_length(tree)} nodes)")
        while True:
            shorter = [option for option in removals(tree) if self.checker.is_valid(option)]
            if not shorter:
                return tree, mean, spent
            option_means = self._means(shorter, SELECT_BASE, count)
            spent += len(shorter) * count
            (best,) = elites(option_means, 1)
            if option_means[best] < mean:
                return tree, mean, spent
            tree, mean = shorter[best], option_means[best]
