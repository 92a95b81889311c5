"""Tidying: the reported tree with nothing left that a reader would strike out.

Learned trees are read by the people who put them on robots. Polishing stops when its
share of the budget is spent, and a shorter tree often gains too little for a screen of
a few hundred episodes to see, so a tree may still carry a second ``tuck``, a stray
``localise`` or a Fallback with one child. Tidying tries every edit that only takes away
(:func:`take_aways`) on many common episodes, paired with the current tree:

- a control node with one child is replaced by its child (whose children join the parent
  when the child is of the parent's kind) unless that is worse beyond ``ACCEPT_Z``
  standard errors of the paired differences: a one-child node says nothing a reader
  needs, and it is nearly always the same tree to the engine;
- a leaf is removed when the tree without it does better on average over the episodes
  (a paired mean gain above 0). Asking more, a gain beyond two standard errors, kept
  leaves whose true gain is about that size half the time, and 20 000 other episodes
  then showed the gain plainly (a scenario 3 tree's second ``move_pick0``: +1.1 +- 1.8
  here, +4.1 +- 1.8 there). A leaf that does nothing still costs its length, so it
  gains; a leaf that helps rarely (a retry) gains nothing and stays.

The best such edit is taken and the edits are tried again from there, until none
qualifies, so at the end no take-away edit improves the tree on its episodes and no
control node has one child (unless dissolving it was worse). Such edits are few
(about one per leaf), and most break the tree: each is screened on the first
:data:`SCREEN_SHARE` of the episodes, and only those not worse there beyond two standard
errors are judged on them all. A round of a 40-node tree then costs about 30 screens and
a few full checks.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from evobt.genome.spans import child_starts, parent_of, subtree_end
from evobt.genome.tokens import UP, Tree, is_control
from evobt.gp.structure import StructureChecker
from evobt.stats import mean_and_margin

ScoreOn = Callable[[list[Tree], int, int], list[list[float]]]
ACCEPT_Z = 2.0
SCREEN_SHARE = 0.1
"""The share of the episodes every take-away is screened on first."""


@dataclass(frozen=True)
class TakeAway:
    tree: Tree
    dissolves: bool
    """True: a one-child control node replaced by its child; False: a leaf removed."""


def take_aways(tree: Tree) -> list[TakeAway]:
    """Every tree one take-away edit from ``tree``, distinct (validity left to the caller)."""
    found: dict[Tree, bool] = {}
    for start, token in enumerate(tree):
        if token == UP:
            continue
        if not is_control(token):
            if start > 0:
                found.setdefault(tree[:start] + tree[start + 1 :], False)
            continue
        children = child_starts(tree, start)
        if len(children) != 1:
            continue
        child = children[0]
        end = subtree_end(tree, start)
        inner = tree[child : end - 1]
        parent = parent_of(tree, start)
        if is_control(inner[0]) and parent is not None and inner[0] == tree[parent]:
            inner = inner[1:-1]  # the child's children join the parent
        found.setdefault(tree[:start] + inner + tree[end:], True)
    found.pop(tree, None)
    return [TakeAway(option, dissolves) for option, dissolves in found.items()]


def one_child_nodes(tree: Tree) -> int:
    """How many control nodes of ``tree`` have a single child."""
    return sum(1 for start, token in enumerate(tree) if is_control(token) and len(child_starts(tree, start)) == 1)


def _not_worse(gain: float, margin: float) -> bool:
    return gain >= -margin


@dataclass(frozen=True)
class Tidied:
    tree: Tree
    edits: int
    episodes: int


def tidy(
    tree: Tree,
    score_on: ScoreOn,
    checker: StructureChecker,
    *,
    base: int,
    count: int,
    tell: Callable[[str], None] = lambda text: None,
) -> Tidied:
    """Take-away edits while one qualifies, each judged on the ``count`` episodes from ``base``."""
    screen_count = max(1, int(count * SCREEN_SHARE))
    screened: dict[Tree, list[float]] = {}
    judged: dict[Tree, list[float]] = {}
    spent = 0

    def score(trees: Sequence[Tree], into: dict[Tree, list[float]], number: int) -> None:
        nonlocal spent
        fresh = [option for option in dict.fromkeys(trees) if option not in into]
        for option, result in zip(fresh, score_on(fresh, base, number), strict=True):
            into[option] = result
        spent += len(fresh) * number

    def paired(option: Tree, current: Tree, values: dict[Tree, list[float]]) -> tuple[float, float]:
        return mean_and_margin([a - b for a, b in zip(values[option], values[current], strict=True)], z=ACCEPT_Z)

    edits = 0
    while True:
        options = [option for option in take_aways(tree) if checker.is_valid(option.tree)]
        if not options:
            break
        tell(f"tidying: {len(options)} edits that only take away, on {count} episodes")
        if screen_count < count:
            score([tree, *(option.tree for option in options)], screened, screen_count)
            options = [option for option in options if _not_worse(*paired(option.tree, tree, screened))]
        score([tree, *(option.tree for option in options)], judged, count)
        best, best_gain = None, -math.inf
        for option in options:
            gain, margin = paired(option.tree, tree, judged)
            qualifies = gain >= -margin if option.dissolves else gain > 0
            if qualifies and (gain > best_gain or (gain == best_gain and option.dissolves)):
                best, best_gain = option, gain
        if best is None:
            break
        tree, edits = best.tree, edits + 1
        tell(f"tidying: edit {edits} taken ({'a one-child node dissolved' if best.dissolves else 'a leaf removed'})")
    return Tidied(tree, edits, spent)
