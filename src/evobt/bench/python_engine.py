"""The engine for Python tasks, before and after: episodes of a ``SimulatorTask`` per CPU second.

Three ways to play the same episodes, taking turns every few episodes, each timed in CPU
time of the process (so that other work on the machine slows them alike, and preemption
not at all) and reported as the median of repeats:

- ``node engine``: :meth:`~evobt.tasks.base.SimulatorTask.score_episode_on_nodes`, the
  readable engine, which builds the tree's node objects anew every episode; every Python
  task's episode ran on it before the fast path;
- ``flat, Python loop``: the fast path where its compiled loop is not built;
- ``fast path``: :meth:`~evobt.tasks.base.SimulatorTask.score_episode`, what learning uses.

The cases: bricks-clutter at its default level with its robust tree and with random trees
of its pool as the GP makes them, and the tutorial's task (docs/tasks.md) likewise.
"""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from evobt.bench.cup_task import CUP_TREE, CupTask
from evobt.engine.flat import COMPILED
from evobt.genome.forms import read_tree
from evobt.genome.tokens import Tree
from evobt.gp.paper.operators import Operators
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, SimulatorTask
from evobt.tasks.bricks import ClutteredBricksTask
from evobt.tasks.bricks.clutter import SOLVED_TREE

WAYS = ("node engine", "flat, Python loop", "fast path")
RANDOM_TREES = 200
RANDOM_LENGTHS = (4, 30)
TREE_SEED = 2021
SEED = 0
BLOCK = 50


@dataclass(frozen=True)
class EngineRow:
    """Episodes per CPU second of one case, each way (``WAYS``), medians of ``repeats``."""

    case: str
    faults: str
    episodes: int
    repeats: int
    rates: dict[str, float]

    @property
    def speed_up(self) -> float:
        return self.rates["fast path"] / self.rates["node engine"]


Scorer = Callable[[Tree, str, RandomStream], EpisodeOutcome]


def _ways(task: SimulatorTask) -> dict[str, Scorer]:
    return {
        "node engine": task.score_episode_on_nodes,
        "flat, Python loop": lambda tree, faults, stream: task.score_episode_on_flat(tree, faults, stream, False),
        "fast path": task.score_episode,
    }


def random_trees(task: SimulatorTask, count: int = RANDOM_TREES) -> list[Tree]:
    """``count`` trees of the task's default pool from the GP's operators, of lengths 4 to 30."""
    vocabulary = task.pools[task.default_pool].vocabulary
    operators = Operators(vocabulary.conditions, vocabulary.actions, RandomStream(TREE_SEED))
    lengths = RandomStream(TREE_SEED + 1)
    low, high = RANDOM_LENGTHS
    return [operators.random_tree(low + lengths.below(high - low + 1)) for _ in range(count)]


def _seconds(score: Scorer, tree: Tree, faults: str, episodes: range) -> float:
    """CPU time of the process: a burst of other work on the machine does not count."""
    start = time.process_time()
    for episode in episodes:
        score(tree, faults, RandomStream.for_episode(SEED, episode))
    return time.process_time() - start


def measure_case(case: str, task: SimulatorTask, trees: Sequence[Tree], episodes_per_tree: int,
                 repeats: int) -> EngineRow:
    """Every tree on episodes ``0 .. episodes_per_tree-1`` at the task's default level, each way.

    The ways take turns every block of at most ``BLOCK`` episodes of one tree, so that a
    burst of other work on the machine slows them alike."""
    ways = _ways(task)
    blocks = [(tree, range(start, min(start + BLOCK, episodes_per_tree)))
              for tree in trees for start in range(0, episodes_per_tree, BLOCK)]
    times: dict[str, list[float]] = {name: [] for name in ways}
    for _ in range(repeats):
        spent = dict.fromkeys(ways, 0.0)
        for tree, episodes in blocks:
            for name, score in ways.items():
                spent[name] += _seconds(score, tree, task.default_faults, episodes)
        for name in ways:
            times[name].append(spent[name])
    episodes = len(trees) * episodes_per_tree
    rates = {name: episodes / statistics.median(spent) for name, spent in times.items()}
    return EngineRow(case, task.default_faults, episodes, repeats, rates)


def measure_python_engine(episodes: int, repeats: int, progress: Callable[[str], None]) -> list[EngineRow]:
    """The four cases, each about ``episodes`` episodes a repeat (random trees: up to 200 of them)."""
    clutter, cup = ClutteredBricksTask(), CupTask()
    count = min(RANDOM_TREES, episodes)
    cases = [
        ("bricks-clutter, SOLVED_TREE", clutter, [read_tree(SOLVED_TREE, clutter.vocabulary)]),
        (f"bricks-clutter, {count} random trees", clutter, random_trees(clutter, count)),
        ("tutorial's cup task, its tree", cup, [read_tree(CUP_TREE, cup.vocabulary)]),
        (f"tutorial's cup task, {count} random trees", cup, random_trees(cup, count)),
    ]
    rows = []
    for case, task, trees in cases:
        progress(f"Python task engine: {case}")
        rows.append(measure_case(case, task, trees, max(1, episodes // len(trees)), repeats))
    return rows


def engine_table(rows: Sequence[EngineRow]) -> list[tuple[str, ...]]:
    """A header and one row per case: episodes/s each way and the fast path over the node engine."""
    fast = "fast path" if COMPILED else "fast path (compiled loop not built: the Python loop)"
    header = ("Python task (episodes per CPU second)", "level", *WAYS[:-1], fast, "fast path / node engine")
    body = [
        (row.case, row.faults, *(f"{row.rates[way]:,.0f}" for way in WAYS), f"{row.speed_up:.1f}x")
        for row in rows
    ]
    return [header, *body]
