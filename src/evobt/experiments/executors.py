"""Executors: where the runs of an experiment run.

``local`` uses a pool of processes on this machine; ``ray`` submits each run as a Ray
task, to a local Ray instance it starts or to an existing cluster (``--ray-address``).
Both call :func:`execute_run` on plain data and hand back :class:`RunOutcome`s as runs
finish, so results never depend on the executor. Run folders must be on a file system
every worker can reach (on a cluster: a shared one).
"""

from __future__ import annotations

import concurrent.futures
import ctypes
import multiprocessing
import os
import signal
import socket
import sys
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures.process import BrokenProcessPool

from evobt.errors import EvobtError
from evobt.experiments.runs import RunOutcome, RunSpec, execute_run

MAX_POOL_RESTARTS = 3
StartedHook = Callable[[int], None]
PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def _end_with(parent: int) -> None:
    """Start of a local worker: end when the experiment's process ends, even by SIGKILL, so
    that no orphan goes on writing a run (and holding its folder's lock) after it. Linux
    only; elsewhere an orphaned worker ends after its current run."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # it ended before the line above
        os._exit(1)


def run_local(specs: Sequence[RunSpec], jobs: int, on_running: StartedHook | None = None) -> Iterator[RunOutcome]:
    """Run on ``jobs`` worker processes. A worker that dies (killed, out of memory) takes
    its pool with it: the pool is restarted and unfinished runs resume from their
    checkpoints; a run whose worker keeps dying is reported as failed."""
    pending = list(specs)
    deaths: dict[tuple[str, int], int] = {}
    context = multiprocessing.get_context("spawn")
    while pending:
        with concurrent.futures.ProcessPoolExecutor(
            max_workers=jobs, mp_context=context, initializer=_end_with, initargs=(os.getpid(),)
        ) as pool:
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


def check_reachable(address: str) -> None:
    """Refuse at once an address where nothing listens (Ray itself would retry for minutes)."""
    if address == "auto":
        return
    target = address.removeprefix("ray://")
    host, _, port_text = target.rpartition(":")
    if not host or not port_text.isdigit() or not 0 < int(port_text) < 65536:
        raise EvobtError(f"a Ray address is host:port, ray://host:port or auto, not {address!r}")
    try:
        with socket.create_connection((host, int(port_text)), timeout=5):
            pass
    except OSError as exc:
        raise EvobtError(f"cannot reach the Ray cluster at {address}: {exc.strerror or exc}") from None


def run_ray(
    specs: Sequence[RunSpec], jobs: int, address: str | None, on_running: StartedHook | None = None
) -> Iterator[RunOutcome]:
    """Run each spec as a Ray task (one CPU each; retried if its worker dies)."""
    try:
        import ray
    except ImportError:
        raise EvobtError("the ray executor needs Ray: pip install 'evobt[ray]'") from None
    started_here = not ray.is_initialized()
    if started_here:
        if address:
            check_reachable(address)
        try:
            if address:
                ray.init(address=address, log_to_driver=False)
            else:
                ray.init(
                    address="local",  # a private instance of --jobs CPUs, even when a cluster runs on this machine
                    num_cpus=jobs,
                    include_dashboard=False,
                    log_to_driver=False,
                    configure_logging=False,
                    _node_ip_address="127.0.0.1",  # a local instance stays on the loopback interface
                )
        except ConnectionError as exc:
            raise EvobtError(f"cannot reach the Ray cluster at {address}: {exc}") from None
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
