"""Worker processes on this machine, for :class:`evobt.evaluate.workers.WorkerScorer`.

A pool of ``size`` workers is the run's own process and ``size - 1`` helper processes:
the run's process would otherwise only wait while its batch is scored, and what it
scores itself is never sent (on a machine of two cores, one run on two workers is this
process and one helper). Each helper is a process started with ``spawn`` (a fresh
interpreter, so no lock or thread of the run is copied into it; the user's main script
is kept out of it, :mod:`evobt.evaluate.main_script`) that loads the task
once and then scores pieces sent over a pipe, one at a time. Pieces go to whichever
helper is free, and the run's process takes the others one by one from the end of the
batch, so a slow piece does not hold up the rest.

- A helper that dies (killed, out of memory) is replaced, and its piece is scored again
  by the new one; a piece that has killed :data:`MAX_DEATHS` workers stops the run with
  one line.
- Helpers ignore SIGINT: Ctrl-C at a terminal reaches the whole process group, and the
  run (which defers it to the end of a generation) still needs its helpers to finish
  that generation. They end with the run's process, even when it is killed (Linux), and
  when it closes the pool.
"""

from __future__ import annotations

import contextlib
import ctypes
import multiprocessing
import os
import pickle
import queue
import signal
import sys
import threading
from collections import deque
from dataclasses import dataclass
from multiprocessing.connection import Connection, wait
from multiprocessing.process import BaseProcess
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.jobs import MainScriptUnreachable, Piece, Result, ScoringJob, Stream
from evobt.evaluate.main_script import main_for_helpers, main_runs_on_import
from evobt.gp.cache import BatchScorer

MAX_DEATHS = 3
"""Workers a piece may kill before the run gives up on it."""
START_TIMEOUT_S = 300.0
"""How long a new worker may take to load the task."""
QUEUED_PIECES = 2
"""Pieces a helper holds at once: the one it scores and the next (read off the pipe by a
thread of its own, :func:`_receive_all`)."""
PR_SET_PDEATHSIG = 1  # from <linux/prctl.h>


def end_with_parent(parent: int) -> None:
    """In a child process: end when ``parent`` ends, even by SIGKILL (Linux only)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None).prctl(PR_SET_PDEATHSIG, signal.SIGKILL)
    if os.getppid() != parent:  # it ended before the line above
        os._exit(1)


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def serve(connection: Connection, job_bytes: bytes, parent: int) -> None:
    """A worker's life: load the task, say so, then score pieces until told to stop."""
    end_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        job: ScoringJob = pickle.loads(job_bytes)
        task = job.load_task()
    except BaseException as exc:  # whatever the user's module does on import
        connection.send(("error", _one_line(exc)))
        return
    connection.send(("ready", os.getpid()))
    inbox: queue.SimpleQueue[Any] = queue.SimpleQueue()
    threading.Thread(target=_receive_all, args=(connection, inbox), daemon=True).start()
    scorers: dict[Stream, BatchScorer] = {}
    while True:
        message = inbox.get()
        if message is None:
            return
        index, stream, genomes, episodes = message
        try:
            scorer = scorers.get(stream)
            if scorer is None:
                scorer = scorers[stream] = job.scorer(task, stream)
            fitness, completed = scorer(genomes, episodes)
            connection.send(("done", index, list(fitness), list(completed)))
        except Exception as exc:
            connection.send(("failed", index, _one_line(exc)))


def _receive_all(connection: Connection, inbox: queue.SimpleQueue[Any]) -> None:
    """A helper's reader: every piece sent is taken off the pipe at once, while the piece
    before it is scored. Otherwise a run sending the next piece and a helper sending its
    last results could each wait, for ever, on a pipe the other does not read."""
    while True:
        try:
            message = connection.recv()
        except (EOFError, OSError):
            message = None
        inbox.put(message)
        if message is None:
            return


@dataclass(eq=False)
class _Worker:
    process: BaseProcess
    connection: Connection

    def stop(self) -> None:
        with contextlib.suppress(OSError):
            self.connection.send(None)
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(timeout=5)
        self.connection.close()


class LocalPool:
    """``size`` workers for one scoring job: this process and ``size - 1`` helper processes,
    started by :meth:`start`."""

    def __init__(self, job: ScoringJob, size: int) -> None:
        self.job = job
        self.size = size
        self.restarts = 0
        self.pieces_at_home = 0
        self._job_bytes = pickle.dumps(job)
        self._context = multiprocessing.get_context("spawn")
        self._workers: list[_Worker] = []

    @property
    def started(self) -> bool:
        return bool(self._workers)

    def start(self) -> None:
        """Start every helper and wait until each has loaded the task (refused in one line if it cannot)."""
        if self._workers:
            return
        if self.job.needs_main:
            why = main_runs_on_import()
            if why:
                raise self._main_unreachable(why)
        starting = [self._spawn() for _ in range(max(self.size - 1, 1))]
        try:
            for worker in starting:
                self._await_ready(worker)
        except BaseException:
            for worker in starting:
                worker.stop()
            raise
        self._workers = starting

    def _spawn(self) -> _Worker:
        ours, theirs = self._context.Pipe()
        process = self._context.Process(
            target=serve, args=(theirs, self._job_bytes, os.getpid()), daemon=True, name="evobt-worker"
        )
        with main_for_helpers(self.job.needs_main):
            process.start()
        theirs.close()
        return _Worker(process, ours)

    def _await_ready(self, worker: _Worker) -> None:
        ready = wait([worker.connection, worker.process.sentinel], timeout=START_TIMEOUT_S)
        message: Any = None
        if worker.connection in ready:
            with contextlib.suppress(EOFError, OSError):
                message = worker.connection.recv()
        if isinstance(message, tuple) and message[0] == "ready":
            return
        if isinstance(message, tuple) and message[0] == "error":
            why = message[1]
        elif not ready:
            why = f"no answer in {START_TIMEOUT_S:.0f} s"
        else:
            worker.process.join(timeout=5)
            why = f"the process ended (exit code {worker.process.exitcode})"
        if self.job.needs_main:
            raise self._main_unreachable(f"a worker process could not load it: {why}")
        raise EvobtError(f"task {self.job.task_name!r} cannot be loaded in a worker process: {why}")

    def _main_unreachable(self, why: str) -> MainScriptUnreachable:
        return MainScriptUnreachable(
            f"task {self.job.task_name!r} is defined in the main script, and {why}; put the task in a module "
            "of its own, or the script's run under 'if __name__ == \"__main__\":', to use worker processes"
        )

    def pids(self) -> list[int]:
        return [worker.process.pid for worker in self._workers if worker.process.pid is not None]

    def score(self, stream: Stream, pieces: list[Piece], home: BatchScorer | None = None) -> list[Result]:
        """Each piece's results, in order; ``home`` (this process's scorer of ``stream``)
        scores pieces while the helpers do. A helper that dies is replaced and its piece redone."""
        self.start()
        try:
            return _Batch(self, stream, pieces, home if self.size > 1 else None).score()
        except BaseException:
            self.close()  # pieces still under way would answer the next batch
            raise

    def replace(self, dead: _Worker) -> _Worker:
        dead.process.join(timeout=5)
        dead.connection.close()
        fresh = self._spawn()
        self._await_ready(fresh)
        self._workers[self._workers.index(dead)] = fresh
        self.restarts += 1
        return fresh

    def close(self) -> None:
        workers, self._workers = self._workers, []
        for worker in workers:
            worker.stop()

    def report(self) -> dict[str, Any]:
        return {
            "executor": "local", "workers": self.size, "worker_restarts": self.restarts,
            "pieces_in_run_process": self.pieces_at_home,
        }


class _Batch:
    """One batch's pieces under way: helpers take them from the front, the run's own
    process from the back. Each helper holds :data:`QUEUED_PIECES` pieces, so that it
    starts its next piece at once rather than waiting for this process to hand it one
    between two pieces of its own."""

    def __init__(self, pool: LocalPool, stream: Stream, pieces: list[Piece], home: BatchScorer | None) -> None:
        self.pool, self.stream, self.pieces, self.home = pool, stream, pieces, home
        self.waiting = deque(range(len(pieces)))
        self.results: list[Result | None] = [None] * len(pieces)
        self.deaths = [0] * len(pieces)
        self.queued: dict[_Worker, deque[int]] = {worker: deque() for worker in pool._workers}

    def score(self) -> list[Result]:
        while self.waiting or any(self.queued.values()):
            self._hand_out()
            if self.waiting and self.home is not None:
                self._score_at_home(self.waiting.pop(), self.home)
                self._collect(timeout=0)
            else:
                self._collect(timeout=None)
        return [result for result in self.results if result is not None]

    def _score_at_home(self, index: int, home: BatchScorer) -> None:
        try:
            fitness, completed = home(*self.pieces[index])
        except Exception as exc:  # said as a helper says it: the run's process is one of the workers
            raise self._failed(_one_line(exc)) from None
        self.results[index] = (list(fitness), list(completed))
        self.pool.pieces_at_home += 1

    def _failed(self, why: str) -> EvobtError:
        return EvobtError(f"task {self.pool.job.task_name!r} failed in a worker process: {why}")

    def _hand_out(self) -> None:
        for worker, held in self.queued.items():
            while self.waiting and (not held or len(held) < QUEUED_PIECES and len(self.waiting) > 2):
                index = self.waiting.popleft()
                genomes, episodes = self.pieces[index]
                held.append(index)
                with contextlib.suppress(OSError):  # a dead worker shows on its sentinel below
                    worker.connection.send((index, self.stream, list(genomes), list(episodes)))

    def _collect(self, timeout: float | None) -> None:
        """Take the answers of helpers that have one (waiting up to ``timeout`` s for the first)."""
        busy = [worker for worker, held in self.queued.items() if held]
        if not busy:
            return
        watched = [item for worker in busy for item in (worker.connection, worker.process.sentinel)]
        signalled = set(wait(watched, timeout=timeout))
        for worker in [worker for worker in busy if {worker.connection, worker.process.sentinel} & signalled]:
            answered = 0
            while self.queued.get(worker):
                message = _receive(worker)
                if message is None:  # signalled without an answer: dead; after one, the next is under way
                    if not answered:
                        self._redo(worker)
                    break
                answered += 1
                if message[0] == "failed":
                    raise self._failed(message[2])
                index = self.queued[worker].popleft()
                self.results[index] = (message[2], message[3])

    def _redo(self, dead: _Worker) -> None:
        """The pieces a dead helper held go back to the front, and a new helper takes its place."""
        lost = self.queued.pop(dead)
        for index in lost:
            self.deaths[index] += 1
            if self.deaths[index] >= MAX_DEATHS:
                raise EvobtError(
                    f"worker processes died {self.deaths[index]} times scoring the same episodes "
                    f"(last exit code {dead.process.exitcode})"
                )
        self.waiting.extendleft(reversed(lost))
        self.queued[self.pool.replace(dead)] = deque()


def _receive(worker: _Worker) -> Any:
    """The worker's answer, or None if it died without one."""
    try:
        if worker.connection.poll():
            return worker.connection.recv()
    except (EOFError, OSError):
        pass
    return None
