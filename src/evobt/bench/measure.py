"""The measurements of ``evobt bench``: each is a median over repeats, on one core.

Three views of speed: an evaluator called in-process (episodes/s), the whole
``evobt evaluate --input`` process a user runs (start-up included), and a learning run
(generations/s) when :mod:`evobt.gp` is installed.
"""

from __future__ import annotations

import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

from evobt.errors import EvobtError
from evobt.evaluate.evaluators import Evaluator, get_evaluator
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.tasks.pickplace.settings import PickPlaceSettings

REPEATS = 5
SEED = 0


@dataclass(frozen=True)
class Timing:
    """Median wall time of ``repeats`` runs of ``work`` units (episodes or generations)."""

    work: int
    seconds: float
    repeats: int

    @property
    def rate(self) -> float:
        return self.work / self.seconds if self.seconds > 0 else float("inf")


def median_time(action: Callable[[], object], repeats: int = REPEATS) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def load_engine(name: str) -> Evaluator | None:
    """The evaluator ``name``, or None when it is not installed here."""
    try:
        evaluator = get_evaluator(name)
    except EvobtError:
        return None
    return evaluator if evaluator.name == name else None


def engine_timing(
    evaluator: Evaluator, trees: Sequence[Tree], settings: PickPlaceSettings, episodes_per_tree: int, repeats: int
) -> Timing:
    """Every tree on episodes ``0 .. episodes_per_tree-1``, tree by tree, as ``evobt evaluate`` asks."""
    episodes = range(episodes_per_tree)

    def score_all() -> None:
        for tree in trees:
            evaluator.score(tree, settings, SEED, episodes)

    return Timing(len(trees) * episodes_per_tree, median_time(score_all, repeats), repeats)


def batch_timing(trees: Sequence[Tree], settings: PickPlaceSettings, episodes_per_tree: int, repeats: int) -> Timing:
    """The same pairs in one ``evobt.fast.score_batch`` call, as the learning loop asks."""
    from evobt.fast import score_batch

    pairs = [tree for tree in trees for _ in range(episodes_per_tree)]
    episodes = list(range(episodes_per_tree)) * len(trees)
    return Timing(len(pairs), median_time(lambda: score_batch(pairs, settings, SEED, episodes), repeats), repeats)


def evobt_command() -> list[str]:
    """How to start ``evobt`` as a user does: its script beside this Python, else ``python -m evobt``."""
    script = Path(sys.executable).with_name("evobt")
    if script.exists():
        return [str(script)]
    found = shutil.which("evobt")
    return [found] if found else [sys.executable, "-m", "evobt"]


def _run(command: list[str]) -> None:
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise EvobtError(f"{' '.join(command[:3])} ... failed: {done.stderr.strip()[-300:]}")


def process_timing(trees: Sequence[Tree], faults: str, episodes_per_tree: int, engine: str, repeats: int) -> Timing:
    """Whole ``evobt evaluate --input FILE --episodes N --json`` processes, start-up included."""
    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "trees.txt"
        path.write_text("".join(tree_to_text(tree) + "\n" for tree in trees), encoding="utf-8")
        command = [
            *evobt_command(),
            "evaluate",
            "--input",
            str(path),
            "--episodes",
            str(episodes_per_tree),
            "--faults",
            faults,
            "--engine",
            engine,
            "--json",
        ]
        seconds = median_time(lambda: _run(command), repeats)
    return Timing(len(trees) * episodes_per_tree, seconds, repeats)


def startup_seconds(repeats: int) -> float:
    """Wall time of ``evobt evaluate`` on one tree and one episode: the fixed cost of a process."""
    command = [*evobt_command(), "evaluate", "up", "--episodes", "1"]
    return median_time(lambda: _run(command), repeats)


@dataclass(frozen=True)
class LearningTiming:
    """A learning run of ``generations``, or why none could be measured."""

    faults: str
    generations: int
    seconds: float = 0.0
    episodes: int = 0
    evaluation_seconds: float = 0.0
    skipped: str = ""
    variation: str = ""

    @property
    def rate(self) -> float:
        return self.generations / self.seconds if self.seconds > 0 else 0.0


def learning_timing(faults: str, generations: int, engine: str) -> LearningTiming:
    """One GP run in-process (operators, cache and evaluation; no run folder), if evobt.gp is there."""
    try:
        from evobt.evaluate.scoring import make_scorer
        from evobt.gp.config import LearnConfig
        from evobt.gp.paper.loop import Evolution
        from evobt.gp.paper.variation import PythonVariation
        from evobt.tasks.pickplace.pools import pool

        config = LearnConfig(scenario=1, faults=faults, generations=generations, seed=SEED, preset="paper")
        settings = PickPlaceSettings.of(config.scenario, config.faults, config.delta)
        vocabulary = pool(config.pool).vocabulary
        scorer = make_scorer(settings, config.seed, engine)
        evaluation = [0.0]

        def timed_scorer(genomes: Sequence[Tree], episodes: Sequence[int]) -> tuple[Sequence[float], Sequence[bool]]:
            begin = time.perf_counter()
            scores = scorer(genomes, episodes)
            evaluation[0] += time.perf_counter() - begin
            return scores

        evolution = Evolution(config, vocabulary.conditions, vocabulary.actions, timed_scorer)
        start = time.perf_counter()
        state = evolution.start(time.perf_counter)
        while not evolution.finished(state):
            evolution.step(state, time.perf_counter)
        seconds = time.perf_counter() - start
    except (ImportError, AttributeError, TypeError) as exc:
        return LearningTiming(faults, generations, skipped=f"evobt.gp not usable here ({exc})")
    variation = "Python" if isinstance(evolution.variation, PythonVariation) else "compiled"
    return LearningTiming(faults, state.generation + 1, seconds, state.cache.episodes, evaluation[0], "", variation)


def learn_process_seconds(faults: str, generations: int, engine: str) -> float:
    """A whole ``evobt learn --preset paper`` process (start-up, run folder, final evaluation)."""
    return _learn_seconds(
        ["--preset", "paper", "--faults", faults, "--generations", str(generations), "--engine", engine]
    )


def default_search_seconds(faults: str, engine: str) -> float:
    """A whole ``evobt learn --faults F --seed 1`` process: the default search, as a user runs it."""
    return _learn_seconds(["--faults", faults, "--seed", "1", "--engine", engine])


def _learn_seconds(options: list[str]) -> float:
    with tempfile.TemporaryDirectory() as folder:
        command = [*evobt_command(), "learn", *options, "--quiet", "--out", str(Path(folder) / "run")]
        start = time.perf_counter()
        _run(command)
        return time.perf_counter() - start
