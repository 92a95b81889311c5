"""Watched episodes, as the stepping stones play them: beside plain scoring, same episodes.

On ``dishes`` (noisy), the hand-written tree and random trees of its pool: scored without
watching, watched with a look just after each engine action acts (what the search plays),
and watched with every action wrapped and a look after each tick that ends it (the
definition). Both watched paths must give the same records (checked here, and in the tests).
"""

from __future__ import annotations

from evobt.bench.measure import median_time
from evobt.bench.sections import Section
from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.forms import read_tree
from evobt.gp.paper.operators import Operators
from evobt.gp.stepping_stones import watched_episode
from evobt.rng import RandomStream
from evobt.tasks.chores.dishes import SOLVED_TREE, DishesTask

RANDOM_TREES = 40
SEED = 3


def stones_section(episodes: int, repeats: int) -> Section:
    task = DishesTask()
    vocabulary = task.vocabulary
    operators = Operators(vocabulary.conditions, vocabulary.actions, RandomStream(SEED))
    randoms = [operators.random_tree(1 + size % 24) for size in range(RANDOM_TREES)]
    trees = [read_tree(SOLVED_TREE, vocabulary), *randoms]
    requests = [(tree, k) for tree in trees for k in range(episodes)]
    scorer = make_task_scorer(task, "noisy", SEED)
    scored_trees, scored_episodes = [tree for tree, _ in requests], [k for _, k in requests]

    def watched(every_tick: bool) -> list[tuple[float, int]]:
        return [watched_episode(task, "noisy", tree, RandomStream.for_episode(SEED, k), every_tick=every_tick)
                for tree, k in requests]

    if watched(True) != watched(False):
        raise EvobtError("the two ways of watching an episode disagree")
    seconds = {
        "scored, not watched": median_time(lambda: scorer(scored_trees, scored_episodes), repeats),
        "watched: a look after each act": median_time(lambda: watched(False), repeats),
        "watched: every action wrapped": median_time(lambda: watched(True), repeats),
    }
    count = len(requests)
    slowest = seconds["watched: every action wrapped"]
    rows = [(label, f"{count / value:,.0f}", f"{value / count * 1e6:.1f}", f"{slowest / value:.1f}x")
            for label, value in seconds.items()]
    return Section(
        "Stepping stones' watched episodes (dishes, noisy)",
        ("path", "episodes/s", "us/episode", "vs every action wrapped"), rows,
        f"the hand-written tree and {RANDOM_TREES} random trees x {episodes} episodes, median of {repeats}; "
        "the same records on both watched paths.",
    )
