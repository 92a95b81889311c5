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
0, 1, 2-3, 4-7, 8 or more times). Trees that did the same share a *cell* of an archive,
which keeps the fittest of them. Parents are drawn from the cells evenly, so a tree that
grasped a dish, the first of its kind, breeds as much as the best tree so far, and its
offspring go on to rinse it. The search stops once a tree completes every one of its
episodes (or its budget is spent), and hands the archive's best trees to the main search
as its first generation (:func:`stepping_stones`).

It needs a task that plays its own episodes (:class:`~evobt.tasks.base.SimulatorTask`),
whose conditions can be asked at any moment.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from evobt.engine.flat import flat_tree
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.genome.tokens import Tree, tree_length
from evobt.gp.paper.operators import ADD, CHANGE, DELETE, Operators
from evobt.rng import RandomStream, mix64
from evobt.tasks.base import SimulatorTask

EPISODES = 4
"""Common episodes each tree is played on."""
STOP_COMPLETED = 2
"""The search stops once a tree completes this many of its episodes."""
BATCH = 64
"""Offspring bred between two looks at the stopping rule."""
FIRST_TREES = 256
CROSSOVER_SHARE = 0.3
TOURNAMENT = 4
MUTATION_WEIGHTS = ((ADD, 0.5), (CHANGE, 0.3), (DELETE, 0.2))
"""Chains are grown: additions first."""
EPISODE_SALT = 0x57E9_5707


def bucket(count: int) -> int:
    """0, 1, 2-3, 4-7, 8 or more: doing a thing again counts, ever more coarsely."""
    return min(count, 8).bit_length()


class _Watcher:
    """How often each condition of the vocabulary turned true, and false, during an episode."""

    def __init__(self, checks: Sequence[Behavior]) -> None:
        self.checks = checks
        self.events = [0] * (2 * len(checks))
        self.last = self._read()

    def _read(self) -> list[bool]:
        return [check.update() == Status.SUCCESS for check in self.checks]

    def look(self) -> None:
        now = self._read()
        if now != self.last:
            for index, (before, after) in enumerate(zip(self.last, now, strict=True)):
                if after != before:
                    self.events[2 * index + after] += 1
            self.last = now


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


@dataclass(frozen=True)
class Played:
    """A tree on the common episodes: its mean fitness, the episodes it completed, its cell."""

    fitness: float
    completed: int
    cell: tuple[int, ...]


def play_watched(task: SimulatorTask, faults: str, tree: Tree, seed: int, episodes: int = EPISODES) -> Played:
    """``tree`` on the common episodes of ``seed``, played as scoring plays them, watched."""
    conditions = task.vocabulary.conditions
    flat = flat_tree(tree)
    if flat is None:
        raise ValueError(f"not a well-formed tree: {' '.join(tree)}")
    events = [0] * (2 * len(conditions))
    total, completed = 0.0, 0
    for episode in range(episodes):
        world = task.reset(task.fault_levels[faults], RandomStream.for_episode(seed, episode))
        watcher = _Watcher([task.make_behavior(name, world) for name in conditions])
        behaviors: list[Any] = []
        for token in flat.leaves:
            behavior = task.make_behavior(token, world)
            behaviors.append(behavior if token in conditions else _Watched(behavior, watcher))
        ticks = flat.play(behaviors, task.limits)
        outcome = task.outcome(world, tree, ticks)
        total += outcome.fitness
        completed += bool(outcome.completed)
        events = [a + b for a, b in zip(events, watcher.events, strict=True)]
    return Played(total / episodes, completed, tuple(bucket(count) for count in events))


@dataclass
class Archive:
    """The fittest tree of each cell (ties: the shorter)."""

    elites: dict[tuple[int, ...], tuple[Played, Tree]]

    def offer(self, tree: Tree, played: Played) -> bool:
        held = self.elites.get(played.cell)
        if held is not None:
            best, kept = held
            if (played.fitness, -tree_length(tree)) <= (best.fitness, -tree_length(kept)):
                return False
        self.elites[played.cell] = (played, tree)
        return True

    def parent(self, cells: Sequence[tuple[int, ...]], rng: RandomStream) -> Tree:
        """A cell drawn evenly half the time; else the richest of :data:`TOURNAMENT` drawn
        (the most kinds of things done, then the most episodes completed, then the fittest)."""
        if rng.random() < 0.5:
            return self.elites[cells[rng.below(len(cells))]][1]
        drawn = [cells[rng.below(len(cells))] for _ in range(TOURNAMENT)]
        return self.elites[max(drawn, key=self._richness)][1]

    def _richness(self, cell: tuple[int, ...]) -> tuple[int, int, float]:
        played = self.elites[cell][0]
        return sum(1 for count in cell if count), played.completed, played.fitness

    def best(self, count: int) -> list[Tree]:
        """The ``count`` best trees: those that complete most episodes, then the richest,
        then the fittest."""
        ranked = sorted(self.elites, key=lambda cell: (*(-value for value in self._richness_first(cell)),
                                                       tree_length(self.elites[cell][1]), self.elites[cell][1]))
        return [self.elites[cell][1] for cell in ranked[:count]]

    def _richness_first(self, cell: tuple[int, ...]) -> tuple[int, int, float]:
        richness, completed, fitness = self._richness(cell)
        return completed, richness, fitness


@dataclass(frozen=True)
class Stones:
    """What the search found: the trees it hands on, and what it spent and saw."""

    trees: list[Tree]
    episodes: int
    cells: int
    completes: int
    """Episodes of :data:`EPISODES` the best tree completes."""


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
    control_probability: float = 0.5,
    condition_probability: float = 0.3,
    tell: Callable[[str], None] = lambda text: None,
) -> Stones | None:
    """The archive's best ``hand_on`` trees once one completes every common episode or
    ``budget`` episodes are spent; None when a random tree of the first ones completes an
    episode already (the main search then needs no stepping stones)."""
    rng = RandomStream(mix64(seed ^ EPISODE_SALT))
    episode_seed = mix64(seed ^ EPISODE_SALT) >> 1
    operators = Operators(pool_conditions, pool_actions, rng, control_probability=control_probability,
                          condition_probability=condition_probability)
    archive = Archive({})
    tried: set[Tree] = set()
    spent = 0

    def consider(tree: Tree) -> Played:
        nonlocal spent
        tried.add(tree)
        played = play_watched(task, faults, tree, episode_seed)
        spent += EPISODES
        archive.offer(tree, played)
        return played

    first = {operators.random_tree(1 + rng.below(max(1, 3 * initial_length))) for _ in range(FIRST_TREES)}
    if any(consider(tree).completed for tree in sorted(first)):
        return None
    kinds = [kind for kind, _ in MUTATION_WEIGHTS]
    weights = [weight for _, weight in MUTATION_WEIGHTS]
    while spent < budget:
        cells = sorted(archive.elites)
        for _ in range(BATCH):
            parent = archive.parent(cells, rng)
            if rng.random() < CROSSOVER_SHARE:
                other = archive.parent(cells, rng)
                children = operators.crossover(parent, other)
                offspring = list(children) if children else []
            else:
                child = operators.mutate(parent, _weighted(rng, kinds, weights))
                offspring = [child] if child else []
            for child in offspring:
                if child not in tried:
                    consider(child)
        top = max(played.completed for played, _ in archive.elites.values())
        tell(f"stepping stones: {len(archive.elites)} kinds of trees, {spent:,} episodes, "
             f"best completes {top} of {EPISODES}")
        if top >= STOP_COMPLETED:
            break
    top = max(played.completed for played, _ in archive.elites.values())
    return Stones(archive.best(hand_on), spent, len(archive.elites), top)


def _weighted(rng: RandomStream, items: Sequence[str], weights: Sequence[float]) -> str:
    point = rng.random() * sum(weights)
    for item, weight in zip(items, weights, strict=True):
        point -= weight
        if point < 0:
            return item
    return items[-1]
