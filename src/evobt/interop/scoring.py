"""Episode scoring shared by the external engines.

An external engine only has to run one tree in one world; cube layouts, the fitness and
the per-episode random stream are the reference's (``evobt.tasks.pickplace``), so any
difference in the scores comes from the engine's tick semantics and nothing else.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.pickplace.episode import cube_layouts
from evobt.tasks.pickplace.fitness import episode_cost
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.simulator import PickPlaceWorld

# Runs a compiled tree in a fresh world until the episode limits stop it.
PlayFunction = Callable[[PickPlaceWorld], None]


def score_episodes(
    tree: Tree,
    settings: PickPlaceSettings,
    seed: int,
    episodes: Sequence[int],
    play: PlayFunction,
) -> tuple[list[float], list[bool]]:
    """Fitness and completion per episode, exactly as the reference composes them."""
    length = tree_length(tree)
    fitness: list[float] = []
    completed: list[bool] = []
    for episode in episodes:
        stream = RandomStream.for_episode(seed, episode)
        layouts = cube_layouts(settings.scenario)
        total = 0.0
        done = True
        for layout in layouts:
            world = PickPlaceWorld(layout, settings.faults, stream)
            play(world)
            cost = episode_cost(world, length, settings.delta)
            total = -cost if len(layouts) == 1 else total - cost / len(layouts)
            done = done and world.task_done()
        fitness.append(total)
        completed.append(done)
    return fitness, completed
