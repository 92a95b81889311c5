"""Running an experiment: plan its runs, execute them, report.

Layout of an experiment folder::

    experiment.json           what was asked (experiment, runs, generations, seed)
    <condition>/run-<k>/      one run folder per run (see evobt.learn.session)
    curves.csv, curves.png, curves.svg, summary.md

Running the same command again keeps finished runs and resumes unfinished ones. While
an experiment runs, its folder refuses a second experiment process (and each run folder
another writer): see :mod:`evobt.learn.lock`.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.ray_pool import check_reachable
from evobt.experiments.comparison_report import write_comparison_report
from evobt.experiments.definitions import Experiment, run_seed
from evobt.experiments.executors import run_local, run_ray
from evobt.experiments.report import write_report
from evobt.experiments.runs import RunOutcome, RunSpec, is_finished
from evobt.gp.config import make_config
from evobt.learn.files import atomic_write_text
from evobt.learn.lock import folder_lock
from evobt.learn.session import RunFolder


@dataclass
class ExperimentResult:
    folder: Path
    outcomes: list[RunOutcome] = field(default_factory=list)

    @property
    def failures(self) -> list[RunOutcome]:
        return [outcome for outcome in self.outcomes if not outcome.ok]


def plan(experiment: Experiment, runs: int, base: dict[str, Any], seed: int, folder: Path) -> list[RunSpec]:
    """Every run's configuration. Runs of an experiment that compares searches take the
    seeds ``seed + 1 .. seed + runs`` in every condition, so each search meets the same
    seeds and each run is a plain ``evobt learn --seed N``."""
    specs = []
    for condition in experiment.conditions:
        for index in range(1, runs + 1):
            run = seed + index if experiment.compares_searches else run_seed(seed, condition.name, index)
            config = {**base, **condition.overrides, "seed": run}
            make_config(config)  # refuse a bad configuration before any run starts
            specs.append(RunSpec(condition.name, index, config, str(folder / condition.name / f"run-{index}")))
    return specs


def settings(
    experiment: Experiment,
    runs: int,
    generations: int | None,
    preset: str,
    seed: int,
    final_episodes: int,
    workers: int = 1,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """What ``experiment.json`` records, and the configuration every run starts from. Each
    run scores on ``workers`` processes (1: its own; experiments run runs side by side)."""
    if experiment.compares_searches:
        if preset != "paper":
            raise EvobtError(f"experiment {experiment.name!r} sets the preset of each condition; give no --preset")
    elif generations is None:
        generations = make_config({"preset": preset}).generations
    asked: dict[str, Any] = {
        "experiment": experiment.name,
        "runs": runs,
        "generations": generations,
        "seed": seed,
        "final_episodes": final_episodes,
    }
    if preset != "paper":
        asked["preset"] = preset
    if experiment.task != "pickplace":
        asked["task"] = experiment.task
    base: dict[str, Any] = {"final_episodes": final_episodes, "workers": workers}
    if generations is not None:
        base["generations"] = generations
    if not experiment.compares_searches:
        base["preset"] = preset
    return asked, base


def _minutes(seconds: float) -> str:
    seconds = round(seconds)
    return f"{seconds // 60}:{seconds % 60:02d}"


class ExperimentProgress:
    """``paper: 40/130 done, 2 running, 6:10 left  [2:31]`` on a terminal, redrawn as runs finish.

    Time left: each unfinished run is expected to last as long as the finished runs of its
    condition did on average (their meta.json's wall_s), or all finished runs while its
    condition has none. That work, less what the running runs have done so far, is shared
    by the runs running at once. The executors do not say which run finished, so a run is
    taken to start when the one before it in its slot ends."""

    def __init__(self, name: str, specs: Sequence[RunSpec], enabled: bool) -> None:
        self.name = name
        self.total = len(specs)
        self.enabled = enabled and sys.stderr.isatty()
        self.done = self.failed = 0
        self.started = time.monotonic()
        self.unfinished = Counter(Path(spec.folder).parent for spec in specs)
        self.durations: dict[Path, list[float]] = {}
        self.slots: list[float] = []
        """Start times of the running runs, oldest first."""

    def set_running(self, running: int) -> None:
        self.slots = [time.monotonic()] * running
        self.draw()

    def finished(self, outcome: RunOutcome) -> None:
        self.done += 1
        condition = Path(outcome.folder).parent
        self.unfinished[condition] -= 1
        if outcome.ok:
            wall_s = RunFolder(Path(outcome.folder)).read_meta().get("wall_s")
            if isinstance(wall_s, (int, float)):
                self.durations.setdefault(condition, []).append(float(wall_s))
        else:
            self.failed += 1
        if self.slots:
            self.slots.pop(0)
            if self.total - self.done > len(self.slots):
                self.slots.append(time.monotonic())
        self.draw()

    def time_left(self) -> float | None:
        """Seconds until the last run ends, or None before any run has finished."""
        if not self.durations:
            return None
        overall = statistics.fmean(value for values in self.durations.values() for value in values)
        work = sum(
            count * (statistics.fmean(self.durations[condition]) if condition in self.durations else overall)
            for condition, count in self.unfinished.items()
        )
        now = time.monotonic()
        work -= sum(min(now - start, overall) for start in self.slots)
        return max(work, 0.0) / max(len(self.slots), 1)

    def draw(self) -> None:
        if not self.enabled:
            return
        left = self.time_left()
        estimate = "time left unknown until a run ends" if left is None else f"{_minutes(left)} left"
        failed = f", {self.failed} failed" if self.failed else ""
        sys.stderr.write(
            f"\r{self.name}: {self.done}/{self.total} done, {len(self.slots)} running{failed}, {estimate}  "
            f"[{_minutes(time.monotonic() - self.started)}]\x1b[K"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def check_executor(executor: str, ray_address: str | None) -> None:
    """Refuse an unknown executor or an unreachable cluster before any folder is made."""
    if executor not in ("local", "ray"):
        raise EvobtError(f"unknown executor {executor!r}; use local or ray")
    if executor == "ray" and ray_address:
        check_reachable(ray_address)


def execute(
    name: str, specs: Sequence[RunSpec], *, jobs: int, executor: str, ray_address: str | None, quiet: bool
) -> list[RunOutcome]:
    """Every run of ``specs`` on one executor, with one progress line; outcomes by condition and index.

    Finished runs are kept without a worker's round trip, so a finished experiment resumes at once."""
    progress = ExperimentProgress(name, specs, enabled=not quiet)
    outcomes, todo = [], []
    for spec in specs:
        if is_finished(Path(spec.folder)):
            outcomes.append(RunOutcome(spec.condition, spec.index, spec.folder))
            progress.finished(outcomes[-1])
        else:
            todo.append(spec)
    progress.draw()
    if todo:
        if executor == "local":
            running = run_local(todo, jobs, progress.set_running)
        else:
            running = run_ray(todo, jobs, ray_address, progress.set_running)
        for outcome in running:
            outcomes.append(outcome)
            progress.finished(outcome)
    progress.close()
    return sorted(outcomes, key=lambda outcome: (outcome.condition, outcome.index))


def check_folder(folder: Path, asked: dict[str, Any]) -> None:
    """Record ``asked`` in the folder's experiment.json, or refuse a folder that holds other
    settings. More runs than the folder holds extend it (and are recorded): run k's seed depends on k alone,
    so the runs already made are the first runs of the larger experiment."""
    record = folder / "experiment.json"
    if record.exists():
        try:
            before = json.loads(record.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise EvobtError(f"{record} is damaged; move the folder away or repair it") from None
        if before == asked:
            return
        grows = isinstance(before.get("runs"), int) and asked.get("runs", 0) > before["runs"]
        if not (grows and {**before, "runs": asked["runs"]} == asked):
            differences = ", ".join(f"{k} {before.get(k)!r} -> {v!r}" for k, v in asked.items() if before.get(k) != v)
            raise EvobtError(f"{folder} holds this experiment with other settings ({differences}); use another --out")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EvobtError(f"cannot create {folder}: {exc.strerror or exc}") from None
    atomic_write_text(record, json.dumps(asked, indent=2) + "\n")


def run_experiment(
    experiment: Experiment,
    folder: Path,
    *,
    runs: int = 10,
    generations: int | None = None,
    preset: str = "paper",
    seed: int = 0,
    jobs: int = 1,
    executor: str = "local",
    ray_address: str | None = None,
    final_episodes: int = 1000,
    quiet: bool = False,
    workers: int = 1,
) -> ExperimentResult:
    """Run (or finish) every run of ``experiment`` in ``folder`` and write the report.

    Runs use ``preset`` (the paper's GP by default) with its own number of generations
    unless ``generations`` is given; an experiment that compares searches sets the preset
    of each condition itself.
    """
    asked, base = settings(experiment, runs, generations, preset, seed, final_episodes, workers)
    specs = plan(experiment, runs, base, seed, folder)
    check_executor(executor, ray_address)
    with folder_lock(folder):  # its runs lock their own folders, in the workers
        check_folder(folder, asked)
        outcomes = execute(experiment.name, specs, jobs=jobs, executor=executor, ray_address=ray_address, quiet=quiet)
        finished = [o for o in outcomes if o.ok]
        if experiment.compares_searches:
            write_comparison_report(experiment, folder, runs, finished)
        else:
            write_report(experiment, folder, runs, finished)
    return ExperimentResult(folder, outcomes)
