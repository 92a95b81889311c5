"""Repairing a tree that does not hold in the detailed simulator: a short local search there.

A run's final candidates mostly share what the detailed simulator punishes (a turn of the
base with the arm out), and the state machine cannot rank the edits that remove it: it
does not see the hazard, so such an edit only costs there. The search therefore spreads
its few detailed tries over edits that *behave* differently. Each round lists the trees
one edit from its starting tree (:func:`evobt.gp.racing.neighbours.neighbours`), those
that add a guarded action, a condition and an action in a new branch such as
``f( have_block? tuck )`` (:func:`~evobt.gp.racing.neighbours.guarded_branches`: "tuck
unless holding a cube" before a turn of the base keeps the arm off the table, and no
single leaf added says that), those that put an action standing at several places at
one place (:func:`~evobt.gp.racing.neighbours.relocations`: a second ``localise`` first
run with a cube in hand, moved to the start and the other copy dropped, which no single
edit does) and the swaps of neighbouring children (``tuck`` before ``localise``, so that
a sweep after a place starts with the arm drawn in), that the structural rules allow,
and screens them on :data:`REPAIR_SCREEN` state-machine episodes at the run's level:

- an edit whose success there is lower than the starting tree's by more than the slack
  is dropped (a broken tree fails in both simulators alike, so it would hold);
- of the edits of one kind whose screening episodes come out exactly alike (fitness and
  completion, episode by episode), only the best is kept: the tries are not spent on
  copies of one harmless edit, such as a second ``tuck`` after a ``tuck``. Kinds are kept
  apart because what the state machine cannot tell apart is what the repair looks for: a
  relocation that plays there exactly as a removal may differ in the detailed simulator.
  Every swap is kept: two actions that both succeed in the state machine play alike
  there in either order, so every swap of them would come out like every other;
- the rest are tried best first, removals, guarded actions, relocations, swaps and other
  edits taking turns: what the state machine misses is most often a step too many, whose
  removal it rates lower, a precaution it has no use for, which costs length there, or
  an action run where it does no harm there.

A try is played as a candidate is, given up as soon as it cannot hold. The first that
holds clearly (:meth:`~evobt.learn.detailed_play.Checked.holds_clearly`), and keeps the
state-machine success of the tree being repaired within the slack at every level, is the
repair; a try that holds only at the line is kept in the record, for the confirmation to
settle for when nothing better is found, and the search goes on. After
:data:`REPAIR_TRIES` tries of a round, the next round starts from its try that came
closest (its worst level nearest its state-machine rate), for up to
:data:`REPAIR_ROUNDS` rounds, so a hazard that takes two edits can be removed; while no
try has come closer than its start, a round goes on down its list (a hazard one edit
removes, where every other edit fails alike, may rank anywhere there). The search ends
when ``confirm_in_repair_episodes`` detailed episodes are spent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import zip_longest

from evobt.genome.tokens import Tree, Vocabulary
from evobt.gp.cache import on_common_episodes
from evobt.gp.racing.neighbours import guarded_branches, neighbours, relocations, swaps
from evobt.gp.racing.simplify import removals
from evobt.gp.structure import StructureChecker
from evobt.learn.detailed_play import Checked, Confirmer
from evobt.rng import mix64

REPAIR_SCREEN = 200
"""State-machine episodes on which a round's edits are screened."""
REPAIR_TRIES = 20
"""Edits of one round tried in the detailed simulator."""
REPAIR_ROUNDS = 3
"""Rounds of edits: a repair is up to this many edits from the tree it repairs."""
REPAIR_SALT = 0x2E_9A_12_00


def repair(confirmer: Confirmer, broken: Checked, checker: StructureChecker, tried: list[Checked]) -> Checked | None:
    """A tree a few edits from ``broken`` that holds clearly and keeps its state-machine
    success, or None. Every tree played is appended to ``tried``."""
    config = confirmer.config
    vocabulary = confirmer.machine.pools[config.pool].vocabulary
    spent_before = confirmer.detailed_episodes
    seen = {checked.tree for checked in tried}
    start = broken
    for round_number in range(1, REPAIR_ROUNDS + 1):
        options = ranked_edits(confirmer, start.tree, checker, vocabulary, seen)
        round_tried: list[Checked] = []
        for number, option in enumerate(options, start=1):
            if confirmer.detailed_episodes - spent_before >= config.confirm_in_repair_episodes:
                return None
            if len(round_tried) >= REPAIR_TRIES and _closer(round_tried, start):
                break
            seen.add(option)
            checked = confirmer.in_machine(option)
            if not checked.keeps(broken, confirmer.slack):
                continue
            confirmer.in_detail(checked, f"repair {round_number}.{number}")
            tried.append(checked)
            round_tried.append(checked)
            if checked.holds_clearly(confirmer.slack):
                return checked
        if not _closer(round_tried, start):
            return None
        start = max(round_tried, key=Checked.margin)
    return None


def _closer(round_tried: list[Checked], start: Checked) -> bool:
    """Whether a try of the round came closer to holding than the tree it started from."""
    return any(checked.margin() > start.margin() for checked in round_tried)


def ranked_edits(
    confirmer: Confirmer, tree: Tree, checker: StructureChecker, vocabulary: Vocabulary, seen: set[Tree]
) -> list[Tree]:
    """The valid edits of ``tree`` not yet tried that keep its success on the screening
    episodes within the slack, one per kind and behaviour there (every swap): removals,
    guarded actions added, relocations, swaps and other edits in turn, each kind best first."""
    kinds = [  # (edits, whether edits of the kind that play alike are tried once)
        (removals(tree), True),
        (guarded_branches(tree, sorted(vocabulary.conditions), sorted(vocabulary.actions)), True),
        (relocations(tree), True),
        (swaps(tree), False),
        (neighbours(tree, vocabulary.leaves), True),
    ]
    kind_of: dict[Tree, int] = {}
    for number, (edits, _) in enumerate(kinds):
        for option in edits:
            if option not in seen and option != tree and checker.is_valid(option):
                kind_of.setdefault(option, number)
    screened = screen(confirmer, [tree, *kind_of])
    floor = screened[0].successes - confirmer.slack * REPAIR_SCREEN
    best: dict[tuple[int, Behaviour | Tree], Screened] = {}
    for one in screened[1:]:
        kind = kind_of[one.tree]
        key = (kind, one.behaviour if kinds[kind][1] else one.tree)
        if one.successes >= floor and (key not in best or one.mean > best[key].mean):
            best[key] = one
    ranked: list[list[Tree]] = [[] for _ in kinds]
    for (number, _), one in sorted(best.items(), key=lambda item: -item[1].mean):
        ranked[number].append(one.tree)
    return [option for turn in zip_longest(*ranked) for option in turn if option is not None]


def distinct(confirmer: Confirmer, trees: list[Tree]) -> list[Tree]:
    """``trees`` in their order, less each one whose screening episodes come out exactly as
    an earlier one's: the final candidates are often copies of one behaviour, and where one
    fails in the detailed simulator its copies fail alike."""
    kept: dict[Behaviour, Tree] = {}
    for one in screen(confirmer, trees):
        kept.setdefault(one.behaviour, one.tree)
    return list(kept.values())


Behaviour = tuple[tuple[float, ...], tuple[bool, ...]]


@dataclass(frozen=True)
class Screened:
    """A tree on the screening episodes: what it did, episode by episode, and how well."""

    tree: Tree
    behaviour: Behaviour
    mean: float
    successes: int


def screen(confirmer: Confirmer, trees: list[Tree]) -> list[Screened]:
    """``trees`` on :data:`REPAIR_SCREEN` common state-machine episodes at the run's level."""
    seed = mix64(confirmer.config.seed ^ REPAIR_SALT) >> 1
    score = confirmer.machine_scorer(confirmer.config.faults, seed)
    played = on_common_episodes(score, trees, range(REPAIR_SCREEN))
    confirmer.machine_episodes += len(trees) * REPAIR_SCREEN
    return [
        Screened(tree, (tuple(values), tuple(completed)), math.fsum(values) / REPAIR_SCREEN, sum(completed))
        for tree, (values, completed) in zip(trees, played, strict=True)
    ]
