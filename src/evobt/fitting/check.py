"""``evobt model check``: how well a fitted model ranks trees, beside the hand-written one.

A set of trees (random well-formed trees of the run's pool, and the docs' and user's
trees) is scored on the same episodes in the fitted model, in the task's hand-written
state machine (its ``planning_task``, where it has one) and in the detailed task. The
figures: each model's rank correlation of mean fitness with the detailed task's, and
its error in success rate per tree; and how much of the fitted model's play ran on
fallbacks (pairs of state and action the data never showed).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from evobt.fitting.play import DetailedTask, record_episodes
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream, mix64
from evobt.stats import rank_correlation
from evobt.tasks.check import random_trees
from evobt.tasks.fitted.task import FittedTask

CHECK_SEED_SALT = 0xC4EC
CHECK_TREE_SEED = 0x7EE5


def check_seed(seed: int) -> int:
    return mix64(seed ^ CHECK_SEED_SALT) >> 1


@dataclass
class TreeScores:
    text: str
    named: bool
    """One of the trees given by name (the docs', the user's), not a random one."""
    detailed: tuple[float, float]
    fitted: tuple[float, float]
    hand_written: tuple[float, float] | None


@dataclass
class CheckReport:
    trees: list[TreeScores]
    episodes: int
    fallback_share: float
    fitted_correlation: float
    hand_written_correlation: float | None
    fitted_success_error: tuple[float, float]
    """Mean and largest error in success rate over the trees."""
    hand_written_success_error: tuple[float, float] | None
    source: dict[str, Any] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        return {
            "episodes": self.episodes, "trees": len(self.trees), "fallback_share": self.fallback_share,
            "fitted": {"rank_correlation": self.fitted_correlation,
                       "success_error_mean": self.fitted_success_error[0],
                       "success_error_max": self.fitted_success_error[1]},
            "hand_written": None if self.hand_written_correlation is None else {
                "rank_correlation": self.hand_written_correlation,
                "success_error_mean": self.hand_written_success_error[0],  # type: ignore[index]
                "success_error_max": self.hand_written_success_error[1]},  # type: ignore[index]
            "model_source": self.source,
            "per_tree": [{"tree": t.text, "named": t.named, "detailed": list(t.detailed), "fitted": list(t.fitted),
                          "hand_written": None if t.hand_written is None else list(t.hand_written)}
                         for t in self.trees],
        }


def check_trees(leaves: tuple[str, ...], count: int, named: Sequence[Tree]) -> list[Tree]:
    """``named`` first, then ``count`` random well-formed trees not among them."""
    trees = list(dict.fromkeys(named))
    for tree in random_trees(leaves, count * 2, CHECK_TREE_SEED)[len(leaves):]:
        if len(trees) >= len(named) + count:
            break
        if tree not in trees:
            trees.append(tree)
    return trees


def _means(outcomes: Sequence[tuple[float, bool]]) -> tuple[float, float]:
    return (math.fsum(f for f, _ in outcomes) / len(outcomes), sum(c for _, c in outcomes) / len(outcomes))


def _errors(model: Sequence[tuple[float, float]], detailed: Sequence[tuple[float, float]]) -> tuple[float, float]:
    errors = [abs(m[1] - d[1]) for m, d in zip(model, detailed, strict=True)]
    return (math.fsum(errors) / len(errors), max(errors))


def check_model(fitted: FittedTask, detailed: DetailedTask, faults: str, trees: Sequence[Tree], named: int,
                episodes: int, seed: int, workers: int = 1) -> CheckReport:
    stream_seed = check_seed(seed)
    jobs = [(tree, k) for tree in trees for k in range(episodes)]
    logs = record_episodes(detailed, faults, jobs, stream_seed, workers)
    hand = getattr(detailed.load(), "planning_task", None)
    rows: list[TreeScores] = []
    steps = fallbacks = 0
    for index, tree in enumerate(trees):
        mine = logs[index * episodes:(index + 1) * episodes]
        played = [fitted.play(tree, RandomStream.for_episode(stream_seed, k)) for k in range(episodes)]
        steps += sum(p.steps for p in played)
        fallbacks += sum(p.fallback_steps for p in played)
        hand_scores = None
        if hand is not None:
            hand_scores = _means([(o.fitness, o.completed) for o in (
                hand.score_episode(tree, faults, RandomStream.for_episode(stream_seed, k)) for k in range(episodes))])
        detailed_scores = _means([(log.fitness, log.completed) for log in mine])
        fitted_scores = _means([(p.outcome.fitness, p.outcome.completed) for p in played])
        rows.append(TreeScores(tree_to_text(tree), index < named, detailed_scores, fitted_scores, hand_scores))
    detailed_fitness = [r.detailed[0] for r in rows]
    report = CheckReport(
        rows, episodes, fallbacks / steps if steps else 0.0,
        rank_correlation([r.fitted[0] for r in rows], detailed_fitness), None,
        _errors([r.fitted for r in rows], [r.detailed for r in rows]), None, dict(fitted.model.source),
    )
    if hand is not None:
        hand_rows = [r.hand_written for r in rows]
        report.hand_written_correlation = rank_correlation([h[0] for h in hand_rows], detailed_fitness)  # type: ignore[index]
        report.hand_written_success_error = _errors(hand_rows, [r.detailed for r in rows])  # type: ignore[arg-type]
    return report
