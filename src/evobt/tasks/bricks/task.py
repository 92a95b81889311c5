"""Stacking three bricks into a tower, written only through the public Task API.

A manipulator stands at a table with a blue, a green and a red brick on their spots.
The tower is blue on the goal spot, green on blue, red on green. The fitness rewards
a finished tower built quickly by a small tree, with partial credit along the way so
that the GP can climb to it::

    fitness = 100 * height + 25 * (holding the next brick of the tower)
            + 100 * (tower finished) - 1 * length - 0.5 * time

where ``height`` is how many tower bricks stand in place from the bottom (0 to 3) and
``time`` is the seconds the gripper spent (pick 4 s, place 3 s, a refused action 1 s).
The solved example (:data:`SOLVED_TREE`, length 18) scores 371.5 in a deterministic
episode. The preconditions and effects of the actions, for a planner, are data too
(``planning.toml``, read into ``planning_model``).
"""

from __future__ import annotations

import functools
import tomllib
from collections.abc import Mapping
from importlib import resources

from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, Vocabulary, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool, SimulatorTask
from evobt.tasks.bricks.behaviors import BrickLeaves
from evobt.tasks.bricks.world import HELD, TOWER, BrickFaults, BrickWorld
from evobt.tasks.planning import PlanningModel, planning_model_from_toml

FAULT_LEVELS: Mapping[str, BrickFaults] = {
    "deterministic": BrickFaults(),
    "noisy": BrickFaults(pick_fail=0.2, slip=0.1),
    "hard": BrickFaults(pick_fail=0.3, slip=0.2),
}

SOLVED_TREE = (
    "f( tower_done? s( f( blue_at_goal? s( pick_blue place_at_goal ) ) "
    "f( green_on_blue? s( pick_green place_on_blue ) ) "
    "f( red_on_green? s( pick_red place_on_green ) ) ) )"
)
"""A tree that builds the tower: each brick in turn unless it already stands in place.

A failed grasp or a slipped brick makes the root fail for one tick; the next tick
finds the same step undone and tries it again, until the episode's failure limit."""

HEIGHT_REWARD, NEXT_BRICK_REWARD, DONE_REWARD = 100.0, 25.0, 100.0
LENGTH_COST, TIME_COST = 1.0, 0.5


def _data(file: str) -> str:
    return resources.files("evobt.tasks.bricks").joinpath(file).read_text(encoding="utf-8")


def _pools(file: str) -> dict[str, Pool]:
    """The pools of a TOML file of this package: a table per pool."""
    return {
        name: Pool(name, entry["description"], Vocabulary(tuple(entry["conditions"]), tuple(entry["actions"])))
        for name, entry in tomllib.loads(_data(file)).items()
    }


def brick_fitness(world: BrickWorld, length: int) -> float:
    tower = world.tower
    height = world.tower_height()
    next_brick = tower[height] if height < len(tower) else None
    holding_next = next_brick is not None and world.where[next_brick] == HELD
    return (
        HEIGHT_REWARD * height
        + NEXT_BRICK_REWARD * holding_next
        + DONE_REWARD * (height == len(tower))
        - LENGTH_COST * length
        - TIME_COST * world.time
    )


class BricksTask(SimulatorTask):
    """Brick tower assembly: a :class:`~evobt.tasks.base.SimulatorTask` of its own.

    A variant sets another ``tower``, pools file, fault levels and limits, and says
    where its planning declarations come from (:meth:`declarations`)."""

    name = "bricks"
    tower = TOWER
    pools_file = "pools.toml"
    default_pool = "necessary"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    fitness_threshold = 300.0
    """A run has learnt the task once its best fitness reaches this (a finished tower)."""

    def __init__(self) -> None:
        self.leaves = BrickLeaves(self.tower)
        self.vocabulary = self.leaves.vocabulary
        self.pools = _pools(self.pools_file)
        self.planning_model = self.declarations()

    def declarations(self) -> PlanningModel:
        """The preconditions and effects of the actions, as written in ``planning.toml``."""
        return planning_model_from_toml(_data("planning.toml"), "bricks planning.toml")

    def noise_free(self, faults: str) -> bool:
        return self.fault_levels[faults].noise_free

    def reset(self, faults: BrickFaults, stream: RandomStream) -> BrickWorld:
        return BrickWorld(faults, stream, self.tower)

    def make_behavior(self, token: str, world: BrickWorld) -> Behavior:
        return self.leaves.make_behavior(token, world)

    def outcome(self, world: BrickWorld, tree: Tree, ticks: int) -> EpisodeOutcome:
        return EpisodeOutcome(brick_fitness(world, _length(tree)), world.tower_done(), world.time, ticks)


_length = functools.lru_cache(maxsize=4096)(tree_length)
"""A tree's length, counted once for the many episodes it plays."""
