"""One scored episode of a tree on the pick-and-place task (readable reference path)."""

from __future__ import annotations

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


def cube_layouts(scenario: int) -> list[list[int]]:
    """The cube spawns of each layout a tree is scored on, per scenario."""
    if scenario == 1:
        return [[0]]
    if scenario == 2:
        return [[0], [1], [2]]
    if scenario == 3:
        return [[0, 1, 2]]
    raise ValueError(f"unknown scenario {scenario}")


def play(tree: Tree, layout: list[int], faults: FaultLevel, stream: RandomStream) -> tuple[PickPlaceWorld, int]:
    """Run ``tree`` once in a fresh world; return the final world and the ticks used."""
    w = PickPlaceWorld(layout, faults, stream)
    root = build_tree(tree, lambda token: make_behavior(token, w))
    ticks = run_episode(root, EpisodeLimits())
    return w, ticks


def score_episode(
    tree: Tree, scenario: int, faults: FaultLevel, delta: float, stream: RandomStream
) -> EpisodeOutcome:
    """Fitness of one episode. Scenario 2 plays the three layouts in turn on one stream
    and averages them; it is completed only when all three are."""
    layouts = cube_layouts(scenario)
    length = tree_length(tree)
    fitness = 0.0
    completed = True
    time = 0.0
    ticks = 0
    for layout in layouts:
        w, used = play(tree, layout, faults, stream)
        cost = episode_cost(w, length, delta)
        if len(layouts) == 1:
            fitness = -cost
        else:
            fitness += -cost / len(layouts)
        completed = completed and w.task_done()
        time += w.time
        ticks += used
    return EpisodeOutcome(fitness, completed, time / len(layouts), ticks)
