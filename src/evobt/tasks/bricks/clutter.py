"""Stacking four bricks when the table is not tidy: a harder variant of the brick task.

The tower is blue on the goal spot, then green, red and yellow. At a *cluttered* level
one brick starts out of place, on the goal spot or on another brick (drawn from the
episode's stream): often in the way, standing on the goal spot or on a brick that must
be picked before it. A tree that only builds the tower, as planned for the tidy start,
is stuck there (in 9 of the 16 layouts); a robust one first puts every brick but blue
that is not on the table back on it (:data:`SOLVED_TREE`). The noisy levels add failed
grasps and slips, so the episode's failure limit is twice the brick task's.

The fitness is the brick task's, for a tower of four.
"""

from __future__ import annotations

from collections.abc import Mapping

from evobt.engine.episode import EpisodeLimits
from evobt.tasks.bricks.declarations import planning_model
from evobt.tasks.bricks.task import BricksTask
from evobt.tasks.bricks.world import BrickFaults
from evobt.tasks.planning import PlanningModel

FAULT_LEVELS: Mapping[str, BrickFaults] = {
    "deterministic": BrickFaults(),
    "cluttered": BrickFaults(cluttered=True),
    "noisy": BrickFaults(pick_fail=0.2, slip=0.1, cluttered=True),
    "hard": BrickFaults(pick_fail=0.3, slip=0.2, cluttered=True),
}

SOLVED_TREE = (
    "f( tower_done? s( f( blue_at_goal? s( f( green_on_table? s( pick_green put_down ) ) "
    "f( red_on_table? s( pick_red put_down ) ) f( yellow_on_table? s( pick_yellow put_down ) ) "
    "pick_blue place_at_goal ) ) "
    "f( green_on_blue? s( pick_green place_on_blue ) ) "
    "f( red_on_green? s( pick_red place_on_green ) ) "
    "f( yellow_on_red? s( pick_yellow place_on_red ) ) ) )"
)
"""A robust tree (length 38): before blue goes to the goal spot, every other brick not on
the table is picked and put down there, which frees the goal spot and uncovers every
brick; a misplaced blue is simply picked. It completes every cluttered start, and nearly
every episode of the noisy level."""


class ClutteredBricksTask(BricksTask):
    """Four bricks, cluttered starts, failed grasps and slips."""

    name = "bricks-clutter"
    tower = ("blue", "green", "red", "yellow")
    pools_file = "clutter_pools.toml"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    fitness_threshold = 400.0
    """A finished tower (500 less the tree's length and time); an unfinished one earns 325 at most."""
    limits = EpisodeLimits(max_failures=10)
    """Twice the failures the brick task allows: four bricks and a brick to clear out of the
    way take up to ten actions, and each may fail at the noisy levels."""

    def declarations(self) -> PlanningModel:
        """Made for the four-brick tower by the same code as the brick task's ``planning.toml``."""
        return planning_model(self.tower)
