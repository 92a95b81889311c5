"""The brick tasks' outcomes, pinned: every episode of many trees at every level gives what
the brick behaviors and world of evobt 0.2.0 gave (commit 358f759, on the node engine),
field for field, so that making them faster changed no outcome."""

from __future__ import annotations

import hashlib

import pytest

from evobt.genome.forms import read_tree
from evobt.rng import RandomStream
from evobt.tasks.base import SimulatorTask
from evobt.tasks.bricks import SOLVED_TREE, BricksTask, ClutteredBricksTask
from evobt.tasks.bricks.clutter import SOLVED_TREE as CLUTTER_SOLVED_TREE
from tree_samples import mutants, wild_trees

PLANNED = (
    "s( f( blue_at_goal? s( f( holding_blue? s( hand_empty? blue_clear? blue_on_table? pick_blue ) ) goal_free? "
    "place_at_goal ) ) f( green_on_blue? s( f( holding_green? s( hand_empty? green_clear? green_on_table? "
    "pick_green ) ) blue_clear? place_on_blue ) ) f( red_on_green? s( f( holding_red? s( hand_empty? red_clear? "
    "red_on_table? pick_red ) ) green_clear? place_on_green ) ) "
)
"""The start of the plan for the planning pool (``evobt plan --task bricks --pool planning``): a tree of
every kind of condition."""
CLUTTER_PLANNED = (
    PLANNED + "f( yellow_on_red? s( f( holding_yellow? s( hand_empty? yellow_clear? yellow_on_table? pick_yellow ) ) "
    "red_clear? red_on_green? green_on_blue? blue_at_goal? place_on_red ) ) )"
)

PINNED = {
    "bricks": (BricksTask(), (SOLVED_TREE, PLANNED + ")"), 1,
               "deef488eff03ec3064f8df1101c5d65cd57d2431eceaf3b03c1187575caeeab7"),
    "bricks-clutter": (ClutteredBricksTask(), (CLUTTER_SOLVED_TREE, CLUTTER_PLANNED), 2,
                       "1b0b661e8cf9d93e3f3c41edd2f614e87043a14418845ceb0ab9edae37a648a1"),
}


def outcomes_digest(task: SimulatorTask, examples: tuple[str, ...], seed: int) -> str:
    """SHA-256 of (fitness, completed, time, ticks) of 8 episodes of each tree at every level, in
    order; the trees: each example, 60 near-copies of each, 100 rule-breaking random trees."""
    digest = hashlib.sha256()
    leaves = task.vocabulary.leaves
    trees = []
    for example in examples:
        tree = read_tree(example, task.vocabulary)
        trees += [tree, *mutants(tree, seed, leaves, 60)]
    trees += wild_trees(seed, leaves, 100)
    for level in task.fault_levels:
        for tree in trees:
            for episode in range(8):
                outcome = task.score_episode(tree, level, RandomStream.for_episode(seed, episode))
                digest.update(repr((outcome.fitness, outcome.completed, outcome.time, outcome.ticks)).encode())
    return digest.hexdigest()


@pytest.mark.parametrize("name", PINNED)
def test_every_outcome_is_that_of_the_first_brick_behaviors(name: str) -> None:
    task, examples, seed, pinned = PINNED[name]
    assert outcomes_digest(task, examples, seed) == pinned
