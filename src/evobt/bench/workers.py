"""Whole learning runs of Python tasks on one process, on worker processes and on Ray.

A run's episodes/s is what a user waits for: the episodes it scored (evolution, final
choice, fresh episodes) over its wall time, start-up of the workers included. The same
run is made with each executor, side by side, and the results must be the same run.
"""

from __future__ import annotations

import json
import multiprocessing
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from evobt.bench.sections import Section
from evobt.errors import EvobtError
from evobt.gp.config import make_config
from evobt.learn import learn

TASKS = (
    ("bricks-clutter", "noisy", "bricks-clutter, noisy"),
    ("evobt.bench.cup_task:CupTask", "slippery", "the tutorial's cup task, slippery"),
)
SETUPS = (
    ("1 process", {"workers": 1}), ("2 workers", {"workers": 2}), ("Ray, 2 CPUs", {"workers": 2, "executor": "ray"}),
)


@dataclass(frozen=True)
class RunTiming:
    episodes: int
    seconds: float
    tree: str

    @property
    def rate(self) -> float:
        return self.episodes / self.seconds


def timed_run(task: str, faults: str, budget: int, values: dict[str, object]) -> RunTiming | None:
    """One default-search run of ``task`` at level ``faults`` on ``budget`` episodes (None: Ray missing)."""
    config = make_config({"task": task, "faults": faults, "seed": 1, "episode_budget": budget, **values})
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        try:
            learn(config, Path(folder) / "run", quiet=True)
        except EvobtError as exc:
            if "needs Ray" in str(exc):
                return None
            raise
        seconds = time.perf_counter() - start
        meta = json.loads((Path(folder) / "run" / "meta.json").read_text())
        best = json.loads((Path(folder) / "run" / "best.json").read_text())
    return RunTiming(int(meta["episodes"]) + config.final_episodes, seconds, best["text"])


def _timed_alone(arguments: tuple[str, str, int]) -> RunTiming | None:
    task, faults, budget = arguments
    return timed_run(task, faults, budget, {"workers": 1})


def side_by_side(task: str, faults: str, budget: int) -> RunTiming:
    """Two one-process runs of the same work at once, in two spawned processes: the most
    that any two-way split of one run could give on this machine (its cores, caches and
    memory shared), start-up of the processes included."""
    context = multiprocessing.get_context("spawn")
    start = time.perf_counter()
    with context.Pool(2) as pool:
        first, second = pool.map(_timed_alone, [(task, faults, budget)] * 2)
    seconds = time.perf_counter() - start
    assert first is not None and second is not None
    return RunTiming(first.episodes + second.episodes, seconds, first.tree)


REPEATS = 3
"""Each row's runs; the table gives the median wall time (the machine is noisy)."""
CEILING = "2 runs at once, 1 process each"


def _median(timings: list[RunTiming]) -> RunTiming:
    return sorted(timings, key=lambda timing: timing.seconds)[len(timings) // 2]


def worker_section(budget: int, repeats: int = REPEATS) -> Section:
    rows: list[tuple[str, ...]] = []
    for task, faults, label in TASKS:
        made: dict[str, list[RunTiming | None]] = {name: [] for name, _ in (*SETUPS, (CEILING, None))}
        for _ in range(repeats):  # setups in turn, so that a noisy minute does not fall on one of them
            for name, values in SETUPS:
                made[name].append(timed_run(task, faults, budget, values))
            made[CEILING].append(side_by_side(task, faults, budget))
        base_runs = [timing for timing in made["1 process"] if timing is not None]
        base = _median(base_runs)
        for name, timings in made.items():
            found = [timing for timing in timings if timing is not None]
            if not found:
                rows.append((label, name, "Ray not installed", "", "", ""))
                continue
            timing = _median(found)
            if name == CEILING:
                same = "-"
            else:
                alike = all(one.tree == base.tree and one.episodes == base.episodes for one in found)
                same = "yes" if alike else "NO"
            rows.append(
                (label, name, f"{timing.rate:,.0f}", f"{timing.seconds:.1f}", f"{timing.rate / base.rate:.2f}x", same)
            )
    note = (
        f"One default `evobt learn --task T --faults F --seed 1 --episode-budget {budget}` run per row, made in "
        f"this process, each row {repeats} times, the rows in turn; wall time is the median of a row's runs, and "
        "episodes/s every episode the run scored (its final 1000 fresh ones included) over it, start-up of the "
        "workers or of Ray included. `same run`: the same tree and the same episodes as on one process, every "
        f"time. `{CEILING}`: the 1-process run twice at once, in two processes of their own (its episodes/s counts "
        "both): the most that splitting one run in two could give on this machine."
    )
    return Section(
        "One run on many workers",
        ("task", "executor", "episodes/s", "wall (s)", "vs 1 process", "same run"),
        rows,
        note,
    )
