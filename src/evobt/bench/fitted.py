"""A fitted model's episodes: the compiled loop beside the Python behaviors, same episodes.

The model is fitted to 400 recorded episodes of the state machine at stoch3 (the planner's
tree, its probes and random trees, as ``evobt model fit`` plays them); the trees are the
benchmark's standard trees. Both paths play the same episodes, and must give the same
outcomes (checked here, and in the tests).
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.bench.measure import median_time
from evobt.bench.sections import Section
from evobt.errors import EvobtError
from evobt.fitting.fit import exploratory_fit
from evobt.fitting.play import DetailedTask
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.fitted.task import FittedTask

FIT_EPISODES = 400


def fitted_section(trees: Sequence[Tree], episodes: int, repeats: int) -> Section:
    task = FittedTask(exploratory_fit(DetailedTask("pickplace"), "stoch3", 1, FIT_EPISODES).model)

    def play(compiled: bool) -> list[object]:
        return [task.play(tree, RandomStream.for_episode(3, k), compiled=compiled).outcome
                for tree in trees for k in range(episodes)]

    rows = []
    count = len(trees) * episodes
    if task._machine is None:
        raise EvobtError("the compiled fitted-model loop is not built here: run `make install`")
    if play(True) != play(False):
        raise EvobtError("the compiled fitted-model loop and the Python behaviors disagree")
    seconds = {compiled: median_time(lambda c=compiled: play(c), repeats) for compiled in (True, False)}
    for compiled, label in ((True, "compiled loop"), (False, "Python behaviors")):
        rows.append((label, f"{count / seconds[compiled]:,.0f}", f"{seconds[compiled] / count * 1e6:.1f}",
                     f"{seconds[False] / seconds[compiled]:.1f}x"))
    return Section(
        "A fitted model's episodes (--task model:PATH), fitted to the state machine at stoch3",
        ("path", "episodes/s", "us/episode", "vs Python"), rows,
        f"{len(trees)} standard trees x {episodes} episodes, median of {repeats}; the same outcomes on both paths.",
    )
