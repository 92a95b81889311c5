"""Executors: where the runs of an experiment run.

``local`` uses a pool of processes on this machine; ``ray`` submits each run as a Ray
task, to a local Ray instance it starts or to an existing cluster (``--ray-address``).
Both call :func:`execute_run` on plain data and hand back :class:`RunOutcome`s as runs
finish, so results never depend on the executor. Run folders must be on a file system
every worker can reach (on a cluster: a shared one).
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool

from evobt.evaluate.local_pool import end_with_parent
from evobt.evaluate.main_script import main_for_helpers
from evobt.evaluate.ray_pool import connect, import_ray
from evobt.experiments.runs import RunOutcome, RunSpec, execute_run

MAX_POOL_RESTARTS = 3
StartedHook = Callable[[int], None]


def run_local(specs: Sequence[RunSpec], jobs: int, on_running: StartedHook | None = None) -> Iterator[RunOutcome]:
    """Run on ``jobs`` worker processes. A worker that dies (killed, out of memory) takes
    its pool with it: the pool is restarted and unfinished runs resume from their
    checkpoints; a run whose worker keeps dying is reported as failed."""
    pending = list(specs)
    deaths: dict[tuple[str, int], int] = {}
    context = multiprocessing.get_context("spawn")
    while pending:
        with concurrent.futures.ProcessPoolExecutor(
            max_workers=jobs, mp_context=context, initializer=end_with_parent, initargs=(os.getpid(),)
        ) as pool:
            with main_for_helpers(needed=False):  # runs load their tasks by name: the user's script stays out
                futures = {pool.submit(execute_run, spec): spec for spec in pending}
            if on_running is not None:
                on_running(min(jobs, len(futures)))
            broken: list[RunSpec] = []
            for future in concurrent.futures.as_completed(futures):
                spec = futures[future]
                try:
                    yield future.result()
                except BrokenProcessPool:
                    broken.append(spec)
        pending = []
        for spec in broken:
            key = (spec.condition, spec.index)
            deaths[key] = deaths.get(key, 0) + 1
            if deaths[key] > MAX_POOL_RESTARTS:
                yield RunOutcome(spec.condition, spec.index, spec.folder, "its worker process died repeatedly")
            else:
                pending.append(spec)


def run_ray(
    specs: Sequence[RunSpec], jobs: int, address: str | None, on_running: StartedHook | None = None
) -> Iterator[RunOutcome]:
    """Run each spec as a Ray task (one CPU each; retried if its worker dies)."""
    ray = import_ray()
    started_here = connect(address, jobs)
    try:
        remote = ray.remote(num_cpus=1, max_retries=MAX_POOL_RESTARTS)(execute_run)
        waiting = {remote.remote(spec): spec for spec in specs}
        if on_running is not None:  # a cluster runs as many at once as it has CPUs, whatever --jobs says
            on_running(min(int(ray.cluster_resources().get("CPU", jobs)), len(waiting)))
        while waiting:
            done, _ = ray.wait(list(waiting), num_returns=1)
            for ref in done:
                spec = waiting.pop(ref)
                try:
                    yield ray.get(ref)
                except ray.exceptions.RayError as exc:
                    yield RunOutcome(spec.condition, spec.index, spec.folder, f"Ray task failed: {exc}")
    finally:
        if started_here:
            ray.shutdown()
