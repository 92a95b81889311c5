"""Stepping stones: trees kept for what they make happen, where fitness shows no way.

A task whose fitness pays only at the end (a bonus when every item is done), with no
planning model, gives a search nothing to climb: every tree that does part of the work
costs time and length and earns nothing, so the cheapest tree, one leaf that does
nothing, is the best until a tree happens to finish. Random trees never do when the task
is a chain of several actions per item.

This search keeps instead the trees that make something new happen in the world, as
novelty search (Lehman and Stanley, 2011) and MAP-Elites (Mouret and Clune, 2015) do. A
tree is played on a few common episodes with every condition of the vocabulary watched
after each action's tick; what it did is how often each condition turned true (bucketed:
0, 1, 2-3, 4-7, 8 or more times; a second archive, searched side by side, buckets up to
64). Trees that did the same share a *cell* of an archive, which keeps the fittest of
them. Parents are drawn from the cells evenly, so a tree that grasped a dish, the first
of its kind, breeds as much as the best tree so far, and its offspring go on to rinse it.
The search stops once its fittest tree completes three quarters of its episodes (or its
budget is spent): from there the task's own fitness, which pays for completing, shows the
way; a tree that completes only now and then, but is less fit than one that does
nothing, would be lost at once. It hands the archive's best trees to the main search as
its first generation (:func:`stepping_stones`).

It needs a task that plays its own episodes (:class:`~evobt.tasks.base.SimulatorTask`),
whose conditions can be asked at any moment.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from operator import call
from typing import Any

from evobt.engine.flat import flat_tree
from evobt.engine.leaves import CheckedAction, Condition, InstantAction, TwoTickAction
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.genome.tokens import Tree, tree_length
from evobt.gp.cache import BatchScorer
from evobt.gp.paper.operators import ADD, CHANGE, DELETE, Operators
from evobt.rng import RandomStream, mix64
from evobt.stats import mean_and_margin
from evobt.tasks.base import SimulatorTask

EPISODES = 8
"""Common episodes each tree is played on."""
STOP_COMPLETED = 6
"""The search stops once its fittest tree completes this many of its episodes and, on
:data:`CHECK_EPISODES` others, is fitter than every tree that completes nothing (by more
than its 95 % margin): the main search, which goes by fitness, then starts from a tree
that completes the task and that its races keep. (With 64 check episodes and no margin,
``dishes`` seed 2 handed on a tree of -5.4 over 200 episodes, which the races dropped for
a one-leaf tree of -1; stopping at 4 of 8, it handed on a tree completing 23 % of fresh
episodes, which the races never mended, where at 6 of 8, a batch later, one of 93 %.)"""
CHECK_EPISODES = 200
BATCH = 64
"""Offspring bred between two looks at the stopping rule."""
FIRST_TREES = 256
CROSSOVER_SHARE = 0.3
TOURNAMENT = 4
MUTATION_WEIGHTS = ((ADD, 0.5), (CHANGE, 0.3), (DELETE, 0.2))
"""Chains are grown: additions first."""
EPISODE_SALT = 0x57E9_5707
BARREN_BATCHES = 50
"""Batches in a row that breed only trees tried before, after which the search ends (a
vocabulary so small that its archive has bred all it can)."""


CAP = 8
"""The count from which more is the same: a cell tells 0, 1, 2-3, 4-7 and 8 or more."""
WIDE_CAP = 64
"""The cap of the second archive (:func:`stepping_stones`): 0, 1, 2-3, ..., 32-63, 64 or more."""


def bucket(count: int, cap: int = CAP) -> int:
    """0, 1, 2-3, 4-7, ... ``cap`` or more: doing a thing again counts, ever more coarsely."""
    return min(count, cap).bit_length()


class _Watcher:
    """How often each condition of the vocabulary turned true, and false, during an episode."""

    def __init__(self, checks: Sequence[Behavior]) -> None:
        self.reads = [_reader(check) for check in checks]
        self.events = [0] * (2 * len(checks))
        self.last = list(map(call, self.reads))

    def look(self) -> None:
        now = list(map(call, self.reads))
        if now != self.last:
            for index, (before, after) in enumerate(zip(self.last, now, strict=True)):
                if after != before:
                    self.events[2 * index + after] += 1
            self.last = now


def _reader(check: Behavior) -> Callable[[], bool]:
    """How to ask a condition's behavior: its own check where it is a :class:`Condition`."""
    if isinstance(check, Condition):
        return check.check
    return lambda: check.update() == Status.SUCCESS


class _Watched:
    """An action's behavior, after each of whose ticks the watcher looks at the world."""

    __slots__ = ("inner", "watcher")

    def __init__(self, inner: Behavior, watcher: _Watcher) -> None:
        self.inner, self.watcher = inner, watcher

    def initialise(self) -> None:
        self.inner.initialise()

    def update(self) -> Status:
        status = self.inner.update()
        if status != Status.RUNNING:
            self.watcher.look()
        return status


def _then_look(act: Callable[[], Any], watcher: _Watcher) -> Callable[[], Any]:
    def acted() -> Any:
        result = act()
        watcher.look()
        return result

    return acted


def watch_action(behavior: Behavior, watcher: _Watcher) -> Behavior:
    """``behavior`` with the watcher looking at the world after each tick that ends it.

    The engine's own actions change the world only where they act (``perform``, and a
    :class:`CheckedAction`'s ``refuse``); their other ticks only ask (``done``,
    ``possible``, ``reset_rule``) or repeat a result. Those keep their class, and the
    watcher looks just after they act: the same events as looking after every tick that
    ends them (tested), at a third of the cost, since the behaviors of random trees
    mostly refuse or are done already. Any other behavior is wrapped (:class:`_Watched`)."""
    kind = type(behavior)
    if kind is CheckedAction:
        assert isinstance(behavior, CheckedAction)
        behavior.perform = _then_look(behavior.perform, watcher)
        if behavior.refuse is not None:
            behavior.refuse = _then_look(behavior.refuse, watcher)
        return behavior
    if kind is InstantAction or kind is TwoTickAction:
        assert isinstance(behavior, InstantAction | TwoTickAction)
        behavior.perform = _then_look(behavior.perform, watcher)
        return behavior
    return _Watched(behavior, watcher)


COUNT_BITS = 4
"""Bits of one event count in an episode's record: counts are kept up to 8, which
:func:`bucket` tells from more, so summing the capped counts of a tree's episodes buckets
as summing the counts would."""


def watched_episode(task: SimulatorTask, faults: str, tree: Tree, stream: RandomStream,
                    *, every_tick: bool = False) -> tuple[float, int]:
    """One episode of ``tree``, played as scoring plays it with the conditions watched: its
    fitness, and a record (bit 0: completed; then each condition's rises and falls, capped
    at 8, :data:`COUNT_BITS` bits each) small enough to come back from a worker.
    ``every_tick``: every action wrapped, looking after each tick that ends it (the slower
    definition :func:`watch_action` keeps to; ``evobt bench`` times both)."""
    conditions = task.vocabulary.conditions
    flat = flat_tree(tree)
    if flat is None:
        raise ValueError(f"not a well-formed tree: {' '.join(tree)}")
    world = task.reset(task.fault_levels[faults], stream)
    watcher = _Watcher([task.make_behavior(name, world) for name in conditions])
    behaviors: list[Any] = []
    for token in flat.leaves:
        behavior = task.make_behavior(token, world)
        if token not in conditions:
            behavior = _Watched(behavior, watcher) if every_tick else watch_action(behavior, watcher)
        behaviors.append(behavior)
    ticks = flat.play(behaviors, task.limits)
    outcome = task.outcome(world, tree, ticks)
    record = bool(outcome.completed)
    for index, count in enumerate(watcher.events):
        record |= min(count, 8) << (1 + COUNT_BITS * index)
    return float(outcome.fitness), record


def watched_scorer(task: SimulatorTask, faults: str, seed: int) -> BatchScorer:
    """A batch scorer of watched episodes (episode ``k`` draws from ``(seed, k)``): the
    fitness and the record of :func:`watched_episode` of each request. Workers make it by
    the engine name :data:`WATCHED_ENGINE`."""

    def score(trees: Sequence[Tree], episodes: Sequence[int]) -> tuple[list[float], list[int]]:
        fitness: list[float] = []
        records: list[int] = []
        for tree, episode in zip(trees, episodes, strict=True):
            value, record = watched_episode(task, faults, tree, RandomStream.for_episode(seed, episode))
            fitness.append(value)
            records.append(record)
        return fitness, records

    return score  # type: ignore[return-value]  # records stand where scorers give completed flags


WATCHED_ENGINE = "watched"


@dataclass(frozen=True)
class Played:
    """A tree on the common episodes: its mean fitness, the episodes it completed, and how
    often each condition turned false and true over them (each episode's counts capped at 8)."""

    tree: Tree
    fitness: float
    completed: int
    counts: tuple[int, ...]

    def cell(self, cap: int = CAP) -> tuple[int, ...]:
        """What the tree did, bucketed up to ``cap``: the trees of a cell did the same."""
        return tuple(bucket(count, cap) for count in self.counts)


def play_watched(task: SimulatorTask, faults: str, tree: Tree, seed: int, episodes: int = EPISODES) -> Played:
    """``tree`` on the common episodes of ``seed``, played as scoring plays them, watched."""
    return play_all(watched_scorer(task, faults, seed), [tree], len(task.vocabulary.conditions), episodes)[0]


def play_all(score: BatchScorer, trees: Sequence[Tree], conditions: int, episodes: int = EPISODES) -> list[Played]:
    """Every tree of ``trees`` on episodes ``0 .. episodes - 1`` of a watched scorer, in one batch."""
    requests = [tree for tree in trees for _ in range(episodes)]
    fitness, records = score(requests, list(range(episodes)) * len(trees))
    played = []
    mask = (1 << COUNT_BITS) - 1
    for first, tree in zip(range(0, len(requests), episodes), trees, strict=True):
        mine = [int(record) for record in records[first:first + episodes]]
        counts = [sum((record >> (1 + COUNT_BITS * index)) & mask for record in mine)
                  for index in range(2 * conditions)]
        played.append(Played(tree, math.fsum(fitness[first:first + episodes]) / episodes,
                             sum(record & 1 for record in mine), tuple(counts)))
    return played


@dataclass
class Archive:
    """The fittest tree of each cell (ties: the shorter); cells bucket counts up to ``cap``."""

    elites: dict[tuple[int, ...], Played]
    cap: int = CAP

    def offer(self, played: Played) -> bool:
        cell = played.cell(self.cap)
        held = self.elites.get(cell)
        if held is not None and (played.fitness, -tree_length(played.tree)) <= (held.fitness,
                                                                                 -tree_length(held.tree)):
            return False
        self.elites[cell] = played
        return True

    def parent(self, cells: Sequence[tuple[int, ...]], rng: RandomStream) -> Tree:
        """A cell drawn evenly half the time; else the first by :meth:`breeding_rank` of
        :data:`TOURNAMENT` drawn."""
        if rng.random() < 0.5:
            return self.elites[cells[rng.below(len(cells))]].tree
        drawn = [self.elites[cells[rng.below(len(cells))]] for _ in range(TOURNAMENT)]
        return max(drawn, key=breeding_rank).tree

    def fittest(self) -> Played:
        """The fittest tree's record: what the main search would take first."""
        return max(self.elites.values(), key=lambda played: played.fitness)

    def fittest_completing_nothing(self) -> float:
        """The best fitness of a tree that completes none of the episodes (such as doing nothing)."""
        return max((played.fitness for played in self.elites.values() if not played.completed), default=-math.inf)

    def best(self, count: int) -> list[Tree]:
        """The ``count`` best trees: those that complete most episodes, then those that do
        most kinds of things, then the fittest, then the shorter."""

        def rank(played: Played) -> tuple[int, int, float, int, Tree]:
            kinds, completed, fitness = breeding_rank(played)
            return -completed, -kinds, -fitness, tree_length(played.tree), played.tree

        return [played.tree for played in sorted(self.elites.values(), key=rank)[:count]]


def breeding_rank(played: Played) -> tuple[int, int, float]:
    """The most kinds of things done, then the most episodes completed, then the fittest."""
    return sum(1 for count in played.counts if count), played.completed, played.fitness


@dataclass(frozen=True)
class Stones:
    """What the search found: the trees it hands on, and what it spent and saw."""

    trees: list[Tree]
    episodes: int
    cells: int
    """Cells of every archive."""
    completes: int
    """Episodes of :data:`EPISODES` the fittest tree of the archive handed on completes
    (the most of any, where none found the way)."""
    found_by: int | None = None
    """The search whose fittest tree passed the stopping rule (0: the first), or None."""


def streams(seed: int) -> tuple[int, int]:
    """The seeds of a run's common episodes and of its check episodes, apart from the run's own."""
    common = mix64(seed ^ EPISODE_SALT) >> 1
    return common, mix64(common ^ EPISODE_SALT) >> 1


class _Lineage:
    """One archive and the random stream that breeds it: searches side by side share
    nothing but their episodes."""

    def __init__(self, rng: RandomStream, operators: Operators, cap: int) -> None:
        self.rng, self.operators = rng, operators
        self.archive = Archive({}, cap)
        self.tried: set[Tree] = set()
        self.checked: set[Tree] = set()
        self.barren = 0

    def first_trees(self, initial_length: int) -> list[Tree]:
        rng, operators = self.rng, self.operators
        first = sorted({operators.random_tree(1 + rng.below(max(1, 3 * initial_length))) for _ in range(FIRST_TREES)})
        self.tried.update(first)
        return first

    def offspring(self) -> list[Tree]:
        """:data:`BATCH` children bred from the archive as it stands, less those tried before."""
        rng, operators, archive = self.rng, self.operators, self.archive
        cells = sorted(archive.elites)
        offspring: list[Tree] = []
        for _ in range(BATCH):
            parent = archive.parent(cells, rng)
            if rng.random() < CROSSOVER_SHARE:
                other = archive.parent(cells, rng)
                children = operators.crossover(parent, other)
                bred = list(children) if children else []
            else:
                child = operators.mutate(parent, _weighted(rng, MUTATION_WEIGHTS))
                bred = [child] if child else []
            for child in bred:
                if child not in self.tried:
                    self.tried.add(child)
                    offspring.append(child)
        self.barren = 0 if offspring else self.barren + 1
        return offspring


def stepping_stones(
    task: SimulatorTask,
    faults: str,
    pool_conditions: Sequence[str],
    pool_actions: Sequence[str],
    *,
    seed: int,
    budget: int,
    hand_on: int,
    initial_length: int,
    archives: int = 1,
    control_probability: float = 0.5,
    condition_probability: float = 0.3,
    scorer_for: Callable[[int], BatchScorer] | None = None,
    tell: Callable[[str], None] = lambda text: None,
) -> Stones | None:
    """The best ``hand_on`` trees of the first archive whose fittest completes
    :data:`STOP_COMPLETED` of the common episodes (and passes the check), or, once
    ``budget`` episodes are spent, the best of every archive in turn; None when a random
    tree of the first ones completes an episode already (the main search then needs no
    stepping stones).

    ``archives`` searches run side by side, each from random trees of its own, breeding
    from its own archive, every second one with cells bucketed up to :data:`WIDE_CAP`.
    How deep a search gets depends on its first lucky trees and on its view of what a
    tree did: on ``dishes`` seed 5 the first search completes 4 of 8 episodes from 98 000
    episodes to 250 000, and the wide view, which tells a tree that loads one dish an
    episode from one that loads three, finds the way there while missing it on seeds
    where the first finds it. The first search is the one-archive search, draw for draw.

    Episodes are played in batches by ``scorer_for(seed)``, a :func:`watched_scorer` of the
    episodes of ``seed`` (perhaps on a run's workers): the offspring of a batch are bred
    from the archives as they stood before it, so what is found does not depend on who plays."""
    common_seed, check_seed = streams(seed)
    make_scorer = scorer_for or (lambda stream_seed: watched_scorer(task, faults, stream_seed))
    common, check = make_scorer(common_seed), make_scorer(check_seed)
    watched = len(task.vocabulary.conditions)
    lineages = []
    for index in range(archives):
        rng = RandomStream(mix64(seed ^ EPISODE_SALT) if index == 0 else mix64(seed ^ EPISODE_SALT ^ mix64(index)))
        operators = Operators(pool_conditions, pool_actions, rng, control_probability=control_probability,
                              condition_probability=condition_probability)
        lineages.append(_Lineage(rng, operators, CAP if index % 2 == 0 else WIDE_CAP))
    spent = 0

    def consider(batches: list[list[Tree]]) -> list[Played]:
        """Every lineage's batch played in one call, each tree offered to its own archive."""
        nonlocal spent
        trees = [tree for batch in batches for tree in batch]
        played = play_all(common, trees, watched)
        spent += EPISODES * len(trees)
        records = iter(played)
        for lineage, batch in zip(lineages, batches, strict=True):
            for _ in batch:
                lineage.archive.offer(next(records))
        return played

    if any(played.completed for played in consider([lineage.first_trees(initial_length) for lineage in lineages])):
        return None
    def cells() -> int:
        return sum(len(lineage.archive.elites) for lineage in lineages)

    found: _Lineage | None = None
    while found is None and spent < budget and any(lineage.barren < BARREN_BATCHES for lineage in lineages):
        consider([lineage.offspring() if lineage.barren < BARREN_BATCHES else [] for lineage in lineages])
        leader = max(lineages, key=lambda lineage: lineage.archive.fittest().completed)
        tell(f"stepping stones: {cells()} kinds of trees, "
             f"{spent:,} episodes, the fittest completes {leader.archive.fittest().completed} of {EPISODES}")
        for lineage in lineages:
            fittest = lineage.archive.fittest()
            if fittest.completed >= STOP_COMPLETED and fittest.tree not in lineage.checked:
                lineage.checked.add(fittest.tree)
                values, _records = check([fittest.tree] * CHECK_EPISODES, range(CHECK_EPISODES))
                spent += CHECK_EPISODES
                mean, margin = mean_and_margin(values)
                if mean - margin > lineage.archive.fittest_completing_nothing():
                    found = lineage
                    break
    if found is not None:
        return Stones(found.archive.best(hand_on), spent, cells(), found.archive.fittest().completed,
                      lineages.index(found))
    return Stones(_mixed([lineage.archive for lineage in lineages], hand_on), spent, cells(),
                  max(lineage.archive.fittest().completed for lineage in lineages))


def _mixed(archives: Sequence[Archive], count: int) -> list[Tree]:
    """The best trees of every archive in turn, ``count`` in all: where no search found
    the way, the main search starts from all the ways tried."""
    ranked = [archive.best(count) for archive in archives]
    mixed: list[Tree] = []
    for turn in range(count):
        for trees in ranked:
            if turn < len(trees) and trees[turn] not in mixed and len(mixed) < count:
                mixed.append(trees[turn])
    return mixed


def _weighted(rng: RandomStream, choices: Sequence[tuple[str, float]]) -> str:
    """One of ``choices``' items, drawn by its weight."""
    point = rng.random() * sum(weight for _, weight in choices)
    for item, weight in choices:
        point -= weight
        if point < 0:
            return item
    return choices[-1][0]
