"""Polishing: a local search from the chosen tree, one edit at a time, on common episodes.

Why: the evolved tree is usually one or two edits from a better one (a leaf in the wrong
branch, a useless node that costs a tick), and random variation finds such an edit only
by luck. Here every tree one edit away (:func:`evobt.gp.neighbours.neighbours`) is tried.

Each round narrows the neighbours down in three steps, each on episodes of its own and
on the same episodes for every tree (common random numbers), so that what differs
between two trees is mostly the trees, not their luck. A tree is scored once per step.

1. *Screen*: every neighbour on ``screen_count`` episodes; the best
   ``PROMISING * shortlist`` go on. Gains of a point or less hide in the noise of a few
   hundred episodes, so this step only drops what is clearly worse. With ``quick_count``
   (below ``screen_count``), every neighbour is first scored on that many episodes (the
   first of the screen's) and only the best ``1 / QUICK_KEEP`` of them on all
   ``screen_count``: most neighbours break the tree, which a few dozen episodes show,
   and in large trees (thousands of neighbours) the screen is most of a round's cost.
2. *Screen again*: those on ``SECOND_ROUND`` times as many episodes; the ``shortlist``
   best that beat the current tree go on.
3. *Check*: those on ``check_count`` episodes, compared with the current tree episode by
   episode. The largest mean gain that exceeds ``ACCEPT_Z`` standard errors of the
   paired gains makes the next current tree.

Before each round, the removals alone are screened: one that did no worse than the
current tree on any screening episode (a node that may never change the outcome, whose
small gain in length the noise of other neighbours would hide) is checked as above and,
if it passes, taken without the round's full screening.

When no neighbour passes and ``branches`` (the pool's conditions and actions) is given,
one more round, run the same way, tries the guarded branches
(:func:`evobt.gp.racing.neighbours.guarded_branches`): a condition and an action added at once,
the smallest step that makes a tree handle one more case, and one the single edits
cannot take (the half-built branch scores worse). The next round goes back to single
edits.

Where nothing fails (one episode says everything) the best neighbour of the first step
that beats the current tree is taken at once. It stops after ``rounds`` edits, when no
neighbour passes, or before a round that could take it past ``budget`` episodes. Check
means rise strictly from edit to edit, so it cannot cycle. Like the rest of
:mod:`evobt.gp` it knows trees and numbers only.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from evobt.genome.tokens import Tree
from evobt.gp.racing.neighbours import guarded_branches, neighbours
from evobt.gp.racing.simplify import removals
from evobt.gp.structure import StructureChecker
from evobt.stats import mean_and_margin

ScoreOn = Callable[[list[Tree], int, int], list[list[float]]]
"""Score trees on the same ``count`` episodes from index ``base``: one value list per tree."""

ACCEPT_Z = 2.0
"""How many standard errors of the paired gains a checked edit must gain by."""
PROMISING = 4
"""Neighbours kept from the first screening, per place on the shortlist."""
SECOND_ROUND = 8
"""The second screening's episodes, as a multiple of the first's."""
QUICK_KEEP = 4
"""With a quick screen, one neighbour in this many goes on to the full first screening."""


@dataclass(frozen=True)
class Polished:
    """The polished tree, the edits taken, the episodes spent."""

    tree: Tree
    edits: int
    episodes: int


def paired_gain(new: Sequence[float], old: Sequence[float]) -> tuple[float, float]:
    """Mean of ``new - old`` episode by episode, and its standard error."""
    return mean_and_margin([a - b for a, b in zip(new, old, strict=True)], z=1.0)


class _Means:
    """Mean scores of trees on one fixed set of episodes, each tree scored once."""

    def __init__(self, score_on: ScoreOn, base: int, count: int) -> None:
        self.score_on, self.base, self.count = score_on, base, count
        self.values: dict[Tree, list[float]] = {}
        self.means: dict[Tree, float] = {}
        self.episodes = 0

    def score(self, trees: Sequence[Tree]) -> None:
        fresh = list(dict.fromkeys(tree for tree in trees if tree not in self.means))
        for tree, values in zip(fresh, self.score_on(fresh, self.base, self.count), strict=True):
            self.values[tree] = values
            self.means[tree] = math.fsum(values) / self.count
        self.episodes += len(fresh) * self.count

    def best(self, trees: Sequence[Tree], count: int, above: Tree | None = None) -> list[Tree]:
        """The ``count`` best of ``trees`` (scoring them first), only those above ``above``."""
        self.score(trees if above is None else [*trees, above])
        floor = -math.inf if above is None else self.means[above]
        ranked = sorted((tree for tree in trees if self.means[tree] > floor), key=self.means.__getitem__, reverse=True)
        return ranked[:count]


def _harmless_removals(tree: Tree, shorter: list[Tree], first: _Means, count: int) -> list[Tree]:
    """Up to ``count`` of ``shorter`` (removals from ``tree``) that scored at least as well
    as ``tree`` on every screening episode, shortest first: nodes that may never change
    the outcome, whose small gain in length the noise of other neighbours hides."""
    first.score([tree, *shorter])
    current = first.values[tree]
    harmless = [
        option for option in shorter if all(new >= old for new, old in zip(first.values[option], current, strict=True))
    ]
    return sorted(harmless, key=len)[:count]


def _prune_cost(shorter: list[Tree], first: _Means, checks: _Means, shortlist: int) -> int:
    """The most episodes one look for harmless removals can spend."""
    return sum(option not in first.means for option in shorter) * first.count + (shortlist + 1) * checks.count


def _round_cost(
    options: list[Tree],
    first: _Means,
    second: _Means,
    checks: _Means,
    shortlist: int,
    noisy: bool,
    quick: _Means | None = None,
) -> int:
    """The most episodes one round can spend: the unscreened options (through the quick
    screen if there is one), then the second screening and the checks in full."""
    fresh = sum(option not in first.means for option in options)
    if quick is None:
        cost = fresh * first.count
    else:
        cost = sum(option not in quick.means for option in options) * quick.count
        cost += min(fresh, _quick_keep(len(options), shortlist)) * first.count
    if noisy:
        cost += PROMISING * shortlist * second.count + (shortlist + 1) * checks.count
    return cost


def _quick_keep(count: int, shortlist: int) -> int:
    """How many of ``count`` options a quick screen passes on: a quarter, and never fewer
    than the first screening keeps."""
    return max(PROMISING * shortlist, -(-count // QUICK_KEEP))


def polish(
    tree: Tree,
    score_on: ScoreOn,
    checker: StructureChecker,
    leaves: Sequence[str],
    *,
    screen_base: int,
    screen_count: int,
    check_base: int,
    check_count: int,
    shortlist: int,
    rounds: int,
    budget: int,
    noisy: bool,
    branches: tuple[Sequence[str], Sequence[str]] | None = None,
    quick_count: int = 0,
    tell: Callable[[str], None] = lambda text: None,
    out_of_time: Callable[[], bool] = lambda: False,
) -> Polished:
    """Local search from ``tree``: screening on the episodes from ``screen_base``, checks on
    the ``check_count`` episodes from ``check_base``; guarded branches of
    ``branches = (conditions, actions)`` when single edits no longer pass; no round starts
    once ``out_of_time()`` holds."""
    first = _Means(score_on, screen_base, screen_count)
    second = _Means(score_on, screen_base + screen_count, SECOND_ROUND * screen_count)
    checks = _Means(score_on, check_base, check_count)
    quick = _Means(score_on, screen_base, quick_count) if noisy and 0 < quick_count < screen_count else None
    edits = 0

    def spent() -> int:
        return first.episodes + second.episodes + checks.episodes + (quick.episodes if quick else 0)

    def cost(options: list[Tree]) -> int:
        return _round_cost(options, first, second, checks, shortlist, noisy, quick)

    def take_best(finalists: list[Tree]) -> Tree | None:
        """The finalist with the largest paired gain beyond ``ACCEPT_Z`` standard errors."""
        checks.score([tree, *finalists])
        gains = {option: paired_gain(checks.values[option], checks.values[tree]) for option in finalists}
        passing = [option for option in finalists if gains[option][0] > max(0.0, ACCEPT_Z * gains[option][1])]
        return max(passing, key=lambda option: gains[option][0]) if passing else None

    def taken(what: str) -> None:
        """Say which edit was taken and, under faults, the new tree's estimate."""
        if not noisy:
            tell(f"polishing: edit {edits} taken ({what})")
            return
        values = checks.values[tree]
        mean, half = mean_and_margin(values)
        tell(
            f"polishing: edit {edits} taken ({what}), best {mean:.2f} [{mean - half:.2f}, {mean + half:.2f}]"
            f" on {len(values)} ep"
        )

    def best_edit(options: list[Tree], what: str) -> Tree | None:
        """The round's edit among ``options``: without faults the best screened one that beats
        the current tree, else the best checked one (:func:`take_best`); None if none."""
        if not noisy:
            better = first.best(options, 1, above=tree)
            tell(f"polishing: edit {edits + 1}, {len(options)} {what}")
            return better[0] if better else None
        screened = options if quick is None else quick.best(options, _quick_keep(len(options), shortlist))
        promising = first.best(screened, PROMISING * shortlist)
        finalists = second.best(promising, shortlist, above=tree)
        tell(f"polishing: edit {edits + 1}, {len(options)} {what}, {len(finalists)} checked")
        return take_best(finalists)

    while edits < rounds and not out_of_time():
        if noisy:
            shorter = [option for option in removals(tree) if checker.is_valid(option)]
            if spent() + _prune_cost(shorter, first, checks, shortlist) > budget:
                break
            harmless = _harmless_removals(tree, shorter, first, shortlist)
            chosen = take_best(harmless) if harmless else None
            if chosen is not None:
                tree, edits = chosen, edits + 1
                taken("a node that changes nothing removed")
                continue
        options = [option for option in neighbours(tree, leaves) if checker.is_valid(option)]
        if spent() + cost(options) > budget:
            break
        chosen = best_edit(options, "neighbours")
        if chosen is None and branches is not None:
            grown = [option for option in guarded_branches(tree, *branches) if checker.is_valid(option)]
            if spent() + cost(grown) > budget:
                break
            chosen = best_edit(grown, "guarded branches")
        if chosen is None:
            break
        tree, edits = chosen, edits + 1
        taken("the best of the checked" if noisy else f"fitness {first.means[tree]:.2f}")
    return Polished(tree, edits, spent())
