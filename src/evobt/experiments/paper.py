"""``evobt experiment paper``: figures 6 to 9 and the scenarios, in one run, into one folder.

Layout::

    experiment.json   what was asked (experiment "paper", runs, generations, seed, final episodes)
    report.md         the paper's claims, what the runs measured and a verdict; every figure and table
    faults/ noise/ safety/ scenarios/   each the experiment of that name, as ``evobt experiment NAME`` makes it

All runs of the four experiments go to one executor call, so that every job stays busy
across experiment boundaries and one progress line covers them all; they are ordered by
run index first, so that each condition's first runs finish early (the time-left
estimate learns every condition's duration) and a stopped command has a bit of every
figure. Each sub-folder is locked and records its settings as its own experiment would,
so ``evobt experiment faults --out DIR/faults`` with the same settings resumes it too.
"""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

from evobt.experiments.definitions import experiment
from evobt.experiments.paper_report import Part, write_paper_report
from evobt.experiments.report import write_report
from evobt.experiments.runner import ExperimentResult, check_executor, check_folder, execute, plan, settings
from evobt.gp.config import make_config
from evobt.learn.lock import folder_lock

PAPER_EXPERIMENTS = ("faults", "noise", "safety", "scenarios")
PRESET = "paper"


def run_paper(
    folder: Path,
    *,
    runs: int = 10,
    generations: int | None = None,
    seed: int = 0,
    jobs: int = 1,
    executor: str = "local",
    ray_address: str | None = None,
    final_episodes: int = 1000,
    quiet: bool = False,
    workers: int = 1,
) -> ExperimentResult:
    """Run (or finish) every run of the four experiments with the paper's GP, then write
    each experiment's report and ``report.md``."""
    if generations is None:
        generations = make_config({"preset": PRESET}).generations
    asked = {"experiment": "paper", "runs": runs, "generations": generations, "seed": seed,
             "final_episodes": final_episodes}
    parts = {}
    specs = []
    for name in PAPER_EXPERIMENTS:
        chosen = experiment(name)
        part_asked, base = settings(chosen, runs, generations, PRESET, seed, final_episodes, workers)
        parts[name] = (chosen, part_asked)
        specs += plan(chosen, runs, base, seed, folder / name)
    specs.sort(key=lambda spec: spec.index)  # stable: experiment and condition order within an index
    check_executor(executor, ray_address)
    with ExitStack() as locks:
        locks.enter_context(folder_lock(folder))
        check_folder(folder, asked)
        for name, (_, part_asked) in parts.items():
            locks.enter_context(folder_lock(folder / name))
            check_folder(folder / name, part_asked)
        outcomes = execute("paper", specs, jobs=jobs, executor=executor, ray_address=ray_address, quiet=quiet)
        finished = {}
        for name, (chosen, _) in parts.items():
            mine = [o for o in outcomes if o.ok and Path(o.folder).parent.parent == folder / name]
            finished[name] = Part(chosen, write_report(chosen, folder / name, runs, mine))
        write_paper_report(folder, asked, runs, finished)
    return ExperimentResult(folder, outcomes)
