"""One scored episode of a tree on the pick-and-place task (readable reference path)."""

from __future__ import annotations

from collections.abc import Callable

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome
from evobt.tasks.pickplace.behaviors import make_behavior
from evobt.tasks.pickplace.faults import FaultLevel
from evobt.tasks.pickplace.fitness import episode_cost
from evobt.tasks.pickplace.simulator import PickPlaceWorld

SCENARIOS = (1, 2, 3)

WorldRunner = Callable[[PickPlaceWorld], "int | None"]
"""Runs a tree in a fresh world until the episode limits stop it; returns the ticks if known.
Other engines (BehaviorTree.CPP, py_trees) plug in here and share everything else."""


def cube_layouts(scenario: int) -> list[list[int]]:
    """The cube spawns of each layout a tree is scored on, per scenario."""
    if scenario == 1:
        return [[0]]
    if scenario == 2:
        return [[0], [1], [2]]
    if scenario == 3:
        return [[0, 1, 2]]
    raise ValueError(f"unknown scenario {scenario}")


def run_reference(tree: Tree, w: PickPlaceWorld) -> int:
    """Tick ``tree`` with evobt's own engine in world ``w``; return the ticks used."""
    root = build_tree(tree, lambda token: make_behavior(token, w))
    return run_episode(root, EpisodeLimits())


def play(tree: Tree, layout: list[int], faults: FaultLevel, stream: RandomStream) -> tuple[PickPlaceWorld, int]:
    """Run ``tree`` once in a fresh world; return the final world and the ticks used."""
    w = PickPlaceWorld(layout, faults, stream)
    return w, run_reference(tree, w)


def score_episode(
    tree: Tree,
    scenario: int,
    faults: FaultLevel,
    delta: float,
    stream: RandomStream,
    run: WorldRunner | None = None,
) -> EpisodeOutcome:
    """Fitness of one episode. Scenario 2 plays the three layouts in turn on one stream
    and averages them; it is completed only when all three are. ``run`` ticks the tree
    in each world (evobt's engine by default)."""
    layouts = cube_layouts(scenario)
    length = tree_length(tree)
    fitness = 0.0
    completed = True
    time = 0.0
    ticks = 0
    for layout in layouts:
        w = PickPlaceWorld(layout, faults, stream)
        used = run_reference(tree, w) if run is None else run(w)
        cost = episode_cost(w, length, delta)
        if len(layouts) == 1:
            fitness = -cost
        else:
            fitness += -cost / len(layouts)
        completed = completed and w.task_done()
        time += w.time
        ticks += used or 0
    return EpisodeOutcome(fitness, completed, time / len(layouts), ticks)
