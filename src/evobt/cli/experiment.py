"""``evobt experiment``: the paper's experiments, many runs in parallel, with a report.

With ``--task`` (a task other than pickplace), ``faults`` compares all the task's fault levels.
``paper`` runs faults, noise, safety and scenarios with the paper's GP in one go, into one
folder with one report (report.md) that checks each of the paper's claims.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path

from evobt.cli.options import preset_name, whole_number
from evobt.errors import EvobtError
from evobt.experiments import EXPERIMENTS, Experiment, experiment, run_experiment, task_faults_experiment
from evobt.experiments.definitions import with_methods, with_targets
from evobt.experiments.paper import PAPER_EXPERIMENTS, run_paper
from evobt.gp.presets import OFFERED_PRESETS
from evobt.rng import MAX_SEED
from evobt.tasks.registry import load_task


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("experiment", help="run one of the paper's experiments", description=__doc__)
    parser.add_argument(
        "name", choices=(*EXPERIMENTS, "paper"), help=f"which experiment; paper: {', '.join(PAPER_EXPERIMENTS)} at once"
    )
    parser.add_argument(
        "--task", default="pickplace", help="pickplace (default); for bricks or package.module:NAME, only 'faults'"
    )
    parser.add_argument("--runs", type=whole_number(1, 1000), default=10, help="runs per condition (default 10)")
    parser.add_argument(
        "--generations", type=whole_number(1), help="generations (default: the preset's, 8000 for the paper's GP)"
    )
    parser.add_argument(
        "--preset", type=preset_name, default="paper", metavar="{" + ",".join(OFFERED_PRESETS) + "}",
        help="search of every run (default paper: the paper's GP); 'search' sets its own, 'paper' takes no other",
    )
    parser.add_argument(
        "--methods", metavar="A,B", help="search, planning, transfer: only these of the experiment's methods"
    )
    parser.add_argument(
        "--targets", metavar="A,B", help="search, planning, transfer: only these of the experiment's targets"
    )
    parser.add_argument("--jobs", type=whole_number(1, 1024), default=os.cpu_count() or 1, help="parallel runs")
    parser.add_argument(
        "--workers", type=whole_number(0, 4096), default=1, metavar="N",
        help="processes that score each run's episodes (default 1: its own; 0: one per core)",
    )
    parser.add_argument("--executor", choices=("local", "ray"), default="local", help="where runs run")
    parser.add_argument("--ray-address", help="join this Ray cluster (default: start a local instance)")
    parser.add_argument("--seed", type=whole_number(0, MAX_SEED), default=0, help="experiment seed (default 0)")
    parser.add_argument("--final-episodes", type=whole_number(1), default=1000, help="episodes re-scoring best trees")
    parser.add_argument("--out", type=Path, help="experiment folder (default experiments/NAME)")
    parser.add_argument("--quiet", action="store_true", help="no progress display")
    parser.set_defaults(run=run)


def _experiment(name: str, task: str) -> tuple[Experiment, str]:
    """The experiment and its default folder name."""
    if task == "pickplace":
        return experiment(name), name
    if name != "faults":
        raise EvobtError(f"experiment {name!r} is the paper's, for the pickplace task only; with --task use faults")
    loaded = load_task(task)
    return task_faults_experiment(task, loaded), f"{loaded.name}-faults"


def _only_chosen(chosen: Experiment, args: argparse.Namespace) -> Experiment:
    """The experiment on the methods and targets of ``--methods`` and ``--targets``."""
    if not (args.methods or args.targets):
        return chosen
    if chosen.comparison is None:
        flag = "--methods" if args.methods else "--targets"
        raise EvobtError(f"experiment {args.name!r} compares no methods; {flag} is for search, planning and transfer")
    comparison = chosen.comparison
    if args.methods:
        comparison = with_methods(comparison, [name.strip() for name in args.methods.split(",")])
    if args.targets:
        comparison = with_targets(comparison, [name.strip() for name in args.targets.split(",")])
    return dataclasses.replace(chosen, comparison=comparison, conditions=comparison.conditions())


def run(args: argparse.Namespace) -> int:
    if args.ray_address and args.executor != "ray":
        raise EvobtError("--ray-address goes with --executor ray")
    common = {
        "runs": args.runs,
        "generations": args.generations,
        "seed": args.seed,
        "jobs": args.jobs,
        "executor": args.executor,
        "ray_address": args.ray_address,
        "final_episodes": args.final_episodes,
        "quiet": args.quiet,
        "workers": args.workers,
    }
    if args.name == "paper":
        if args.task != "pickplace" or args.preset != "paper":
            raise EvobtError("experiment 'paper' runs the paper's GP on the pickplace task; give no --task or --preset")
        folder = args.out or Path("experiments") / "paper"
        result = run_paper(folder, **common)
        report = folder / "report.md"
    else:
        chosen, default_name = _experiment(args.name, args.task)
        chosen = _only_chosen(chosen, args)
        folder = args.out or Path("experiments") / default_name
        result = run_experiment(chosen, folder, preset=args.preset, **common)
        report = folder / "summary.md"
    for failure in result.failures:
        where = Path(failure.folder).relative_to(folder)
        print(f"error: run {where.as_posix()} failed: {failure.error}", file=sys.stderr)
    if not args.quiet:
        print(f"report: {report}")
    return 1 if result.failures else 0
