"""What a worker of a run needs and does: the scoring job, the pieces of a batch, a pool.

Shared by :mod:`evobt.evaluate.workers` (which cuts batches and merges their results)
and the pools that score pieces (:mod:`evobt.evaluate.local_pool`,
:mod:`evobt.evaluate.ray_pool`).
"""

from __future__ import annotations

import pickle
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer
from evobt.tasks.base import Task

MIN_PIECE = 16
"""Fewest requests in a piece (fewer cost more to send than to score)."""


class MainScriptUnreachable(EvobtError):
    """A task that only the user's main script defines cannot reach the helper processes
    (importing that script in a helper would run it again, or it has no file): the run
    then scores in its own process."""


@dataclass(frozen=True)
class ScoringJob:
    """What a worker needs to score a run's episodes: the task and the engine.

    ``task_bytes`` is the pickled task; when the task cannot be pickled it is ``None``
    and workers load the task by ``task_name``. The fault level and the seed come with
    each piece (a :data:`Stream`), since a run scores its learning and its fresh episodes
    with different seeds, and a confirmation at more than one level."""

    task_name: str
    task_bytes: bytes | None
    engine: str
    task_options: tuple[tuple[str, Any], ...] = ()
    """What the task is made with when made by name (a scenario, say)."""

    @classmethod
    def of(cls, task: Task, task_name: str, engine: str, options: dict[str, Any] | None = None) -> ScoringJob:
        try:
            data: bytes | None = pickle.dumps(task)
        except Exception:  # a lambda or an open file among its attributes: workers import it by name
            data = None
        if data is None and ":" not in task_name:
            raise EvobtError(f"task {task_name!r} cannot reach worker processes: it cannot be pickled")
        return cls(task_name, data, engine, tuple(sorted((options or {}).items())))

    @property
    def needs_main(self) -> bool:
        """Whether the pickled task refers to the user's main script (a class defined there)."""
        return self.task_bytes is not None and refers_to_main(self.task_bytes)

    def load_task(self) -> Task:
        if self.task_bytes is not None:
            return pickle.loads(self.task_bytes)
        from evobt.tasks.registry import load_task

        return load_task(self.task_name, check=False, **dict(self.task_options))

    def scorer(self, task: Task, stream: Stream) -> BatchScorer:
        faults, seed = stream
        return make_task_scorer(task, faults, seed, self.engine)


def refers_to_main(data: bytes) -> bool:
    """Whether a pickle names anything of ``__main__``, which only the main script defines
    (a string "__main__" among the data counts too: then the script is imported as before)."""
    import pickletools

    return any(
        arg == "__main__" or (op.name == "GLOBAL" and str(arg).startswith("__main__ "))
        for op, arg, _ in pickletools.genops(data)
    )


Stream = tuple[str, int]
"""The fault level and the seed of a run's episodes: episode ``k`` draws from ``(seed, k)``."""
Piece = tuple[Sequence[Tree], Sequence[int]]
Result = tuple[list[float], list[bool]]


class Pool(Protocol):
    """Workers that score pieces; results come back in the order of the pieces. A pool
    may also score pieces with ``home``, the run's own scorer of the stream, while it waits."""

    size: int
    restarts: int

    @property
    def started(self) -> bool: ...

    def start(self) -> None: ...

    def score(self, stream: Stream, pieces: list[Piece], home: BatchScorer | None = None) -> list[Result]: ...

    def close(self) -> None: ...

    def report(self) -> dict[str, Any]: ...


def deal(count: int, pieces: int, smallest: int = MIN_PIECE) -> list[range]:
    """The indices ``range(count)`` dealt into ``pieces`` shares like cards (share ``j``
    holds ``j``, ``j + pieces``, ...), each of at least ``smallest`` requests where there
    are enough.

    Dealt rather than cut into runs of neighbours, because a batch holds each tree's
    episodes side by side: a run of neighbours may be all of the costliest trees and keep
    the other workers waiting, a dealt share holds a little of every tree."""
    pieces = max(1, min(pieces, count // smallest or 1))
    return [range(first, count, pieces) for first in range(pieces)]
