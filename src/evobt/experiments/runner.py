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
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.experiments.definitions import Experiment, run_seed
from evobt.experiments.executors import check_reachable, run_local, run_ray
from evobt.experiments.report import write_report
from evobt.experiments.runs import RunOutcome, RunSpec
from evobt.experiments.search_report import write_search_report
from evobt.gp.config import make_config
from evobt.learn.files import atomic_write_text
from evobt.learn.lock import folder_lock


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


class ExperimentProgress:
    """``12 done, 2 running, 36 left`` on the terminal, redrawn as runs finish."""

    def __init__(self, name: str, total: int, enabled: bool) -> None:
        self.name = name
        self.total = total
        self.enabled = enabled and sys.stderr.isatty()
        self.done = self.failed = self.running = 0
        self.started = time.monotonic()

    def set_running(self, running: int) -> None:
        self.running = running
        self.draw()

    def finished(self, outcome: RunOutcome) -> None:
        self.done += 1
        self.failed += 0 if outcome.ok else 1
        self.running = min(self.running, self.total - self.done)
        self.draw()

    def draw(self) -> None:
        if not self.enabled:
            return
        left = self.total - self.done - self.running
        failed = f", {self.failed} failed" if self.failed else ""
        elapsed = time.monotonic() - self.started
        sys.stderr.write(
            f"\r{self.name}: {self.done} done, {self.running} running, {left} left{failed}  [{elapsed:.0f}s]   "
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _check_folder(folder: Path, asked: dict[str, Any]) -> None:
    record = folder / "experiment.json"
    if record.exists():
        try:
            before = json.loads(record.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            raise EvobtError(f"{record} is damaged; move the folder away or repair it") from None
        if before != asked:
            differences = ", ".join(f"{k} {before.get(k)!r} -> {v!r}" for k, v in asked.items() if before.get(k) != v)
            raise EvobtError(f"{folder} holds this experiment with other settings ({differences}); use another --out")
        return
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
) -> ExperimentResult:
    """Run (or finish) every run of ``experiment`` in ``folder`` and write the report.

    Runs use ``preset`` (the paper's GP by default) with its own number of generations
    unless ``generations`` is given; an experiment that compares searches sets the preset
    of each condition itself.
    """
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
    base: dict[str, Any] = {"final_episodes": final_episodes}
    if generations is not None:
        base["generations"] = generations
    if not experiment.compares_searches:
        base["preset"] = preset
    specs = plan(experiment, runs, base, seed, folder)
    if executor not in ("local", "ray"):
        raise EvobtError(f"unknown executor {executor!r}; use local or ray")
    if executor == "ray" and ray_address:
        check_reachable(ray_address)
    with folder_lock(folder):  # its runs lock their own folders, in the workers
        _check_folder(folder, asked)
        progress = ExperimentProgress(experiment.name, len(specs), enabled=not quiet)
        progress.draw()
        if executor == "local":
            outcomes_iter = run_local(specs, jobs, progress.set_running)
        else:
            outcomes_iter = run_ray(specs, jobs, ray_address, progress.set_running)
        result = ExperimentResult(folder)
        for outcome in outcomes_iter:
            result.outcomes.append(outcome)
            progress.finished(outcome)
        progress.close()
        result.outcomes.sort(key=lambda outcome: (outcome.condition, outcome.index))
        finished = [o for o in result.outcomes if o.ok]
        if experiment.compares_searches:
            write_search_report(experiment, folder, runs, finished)
        else:
            write_report(experiment, folder, runs, finished)
    return result
