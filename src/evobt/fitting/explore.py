"""The trees a fit plays in the detailed task, and which episodes each gets.

Half the episodes go to the guiding trees: the planner's tree where the task declares
preconditions and effects, and the user's own trees. A quarter play them as they are:
they reach the states on the way to the goal, and their failures show where faults
lead. A quarter play *probes*, each a guiding tree with one action of the pool inserted
before each of its leaves at even odds: they show what that action does in the states
the guides pass through (a ``localise`` where a move has lost the robot, a second
``pick`` after a drop), which a search needs to know to value a recovery, and which the
guides alone never show.
The other half (all, with no guiding tree) go to random well-formed trees of the run's
pool, one episode each: what the actions do near the start, where a search begins.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree
from evobt.plan import make_plan
from evobt.rng import RandomStream
from evobt.tasks.base import Task
from evobt.tasks.check import random_trees

RANDOM_TREE_SEED = 0x5EED


def guiding_trees(task: Task, faults: str, pool: str, given: Sequence[Tree] = ()) -> list[Tree]:
    """The planner's tree (not repaired: repair plays a hand-written model) and ``given``."""
    trees = list(given)
    if getattr(task, "planning_model", None) is not None:
        plan = make_plan(task, faults=faults, pool=pool, repair=False).tree
        if plan not in trees:
            trees.insert(0, plan)
    return trees


def probe(tree: Tree, actions: Sequence[str], stream: RandomStream) -> Tree:
    """``tree`` with one of ``actions`` inserted before each of its leaves, at even odds
    (at least one): a sibling in that leaf's parent, so the action is tried in the states
    the tree passes through; a tree of one leaf becomes a Sequence of two."""
    action = stream.choice(actions)
    if len(tree) == 1:
        return (SEQUENCE, action, tree[0], UP)
    leaves = [i for i, token in enumerate(tree) if token not in (SEQUENCE, FALLBACK, UP)]
    chosen = {i for i in leaves if stream.random() < 0.5} or {stream.choice(leaves)}
    probed: list[str] = []
    for index, token in enumerate(tree):
        if index in chosen:
            probed.append(action)
        probed.append(token)
    return tuple(probed)


def schedule(guides: Sequence[Tree], leaves: tuple[str, ...], episodes: int, first: int = 0,
             seed: int = RANDOM_TREE_SEED) -> list[tuple[Tree, int]]:
    """(tree, episode index) for episodes ``first`` to ``first + episodes - 1``."""
    randoms = random_trees(leaves, episodes, seed)[len(leaves):]
    actions = [leaf for leaf in leaves if not leaf.endswith("?")]
    stream = RandomStream.for_episode(seed, episodes)
    jobs: list[tuple[Tree, int]] = []
    for k in range(episodes):
        index = first + k
        if guides and k % 2 == 0:
            guide = guides[(k // 4) % len(guides)]
            jobs.append((guide if k % 4 == 0 else probe(guide, actions, stream), index))
        else:
            jobs.append((randoms[k // 2 if guides else k], index))
    return jobs
