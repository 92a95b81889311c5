"""Ray tasks as workers, for :class:`evobt.evaluate.workers.WorkerScorer`: on a private
local Ray instance, or on a cluster (``--ray-address``).

Each piece of a batch is one Ray task of one CPU. The task's job (the pickled task,
its level and engine) is put in Ray's object store once; each Ray worker process loads
it on its first piece and keeps it. Ray retries a piece whose worker process or node
dies (:data:`MAX_RETRIES`), on whichever node is left; since a piece gives the same
results wherever it runs, the run does not change. Each piece says which node ran it,
so a run can tell how its work was spread (``meta.json``).
"""

from __future__ import annotations

import hashlib
import logging
import socket
from collections import Counter
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.jobs import Piece, Result, ScoringJob, Stream
from evobt.gp.cache import BatchScorer

MAX_RETRIES = 3
"""Times Ray runs a piece again after its worker process or node died."""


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


def import_ray() -> Any:
    try:
        import ray
    except ImportError:
        raise EvobtError("the ray executor needs Ray: pip install 'evobt[ray]'") from None
    return ray


def connect(address: str | None, cpus: int) -> bool:
    """Join the cluster at ``address``, or start a private local instance of ``cpus`` CPUs
    (even when a cluster started with ``ray start`` runs on this machine). Returns
    whether this call started Ray (and so should shut it down)."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    if address:
        check_reachable(address)
    try:
        if address:
            ray.init(address=address, log_to_driver=False, logging_level=logging.WARNING)
        else:
            ray.init(
                address="local",
                num_cpus=cpus,
                include_dashboard=False,
                log_to_driver=False,
                configure_logging=False,
                _node_ip_address="127.0.0.1",  # a local instance stays on the loopback interface
            )
    except ConnectionError as exc:
        raise EvobtError(f"cannot reach the Ray cluster at {address}: {exc}") from None
    return True


_TASKS: dict[str, tuple[ScoringJob, Any]] = {}
"""In a Ray worker process: the jobs it has loaded and their tasks, by job."""
_SCORERS: dict[tuple[str, Stream], BatchScorer] = {}
"""In a Ray worker process: the scorers it has made, by job and stream."""


def score_piece(job_id: str, job_bytes: bytes, stream: Stream | None, genomes: list, episodes: list) -> tuple:
    """One piece in a Ray worker process: its results and the node that ran it (with no
    stream, only the task is loaded: the check that it reaches the workers)."""
    import pickle

    import ray

    if job_id not in _TASKS:
        job: ScoringJob = pickle.loads(job_bytes)
        _TASKS[job_id] = (job, job.load_task())
    node = ray.get_runtime_context().get_node_id()
    if stream is None:
        return [], [], node
    key = (job_id, (str(stream[0]), int(stream[1])))  # a list when it came through Ray's serialiser
    scorer = _SCORERS.get(key)
    if scorer is None:
        job, task = _TASKS[job_id]
        scorer = _SCORERS[key] = job.scorer(task, key[1])
    fitness, completed = scorer(genomes, episodes)
    return list(fitness), list(completed), node


class RayPool:
    """Ray tasks of one CPU each, on ``size`` CPUs of a private instance or on a cluster."""

    def __init__(self, job: ScoringJob, size: int, address: str = "") -> None:
        self.job = job
        self.size = size
        self.address = address
        self.restarts = 0
        self.nodes: Counter[str] = Counter()
        self._started_ray = False
        self._remote: Any = None
        self._job_ref: Any = None
        self._job_id = ""

    @property
    def started(self) -> bool:
        return self._remote is not None

    def start(self) -> None:
        if self._remote is not None:
            return
        import pickle

        ray = import_ray()
        self._started_ray = connect(self.address or None, self.size)
        if self.address:
            self.size = max(1, int(ray.cluster_resources().get("CPU", self.size)))
        data = pickle.dumps(self.job)
        self._job_id = hashlib.sha256(data).hexdigest()[:16]
        self._job_ref = ray.put(data)
        self._remote = ray.remote(num_cpus=1, max_retries=MAX_RETRIES)(score_piece)
        self._check_loads(ray)

    def _check_loads(self, ray: Any) -> None:
        """Load the task in one worker before any work, so a task no worker can load stops the run at once."""
        try:
            ray.get(self._remote.remote(self._job_id, self._job_ref, None, [], []))
        except ray.exceptions.RayTaskError as exc:
            raise EvobtError(f"task {self.job.task_name!r} cannot be loaded in a Ray worker: {_cause(exc)}") from None

    def score(self, stream: Stream, pieces: list[Piece], home: BatchScorer | None = None) -> list[Result]:
        """Every piece is a Ray task (the driver may be far from the cluster: ``home`` scores none)."""
        self.start()
        ray = import_ray()
        refs = [
            self._remote.remote(self._job_id, self._job_ref, stream, list(genomes), list(episodes))
            for genomes, episodes in pieces
        ]
        try:
            outputs = ray.get(refs)
        except ray.exceptions.RayTaskError as exc:
            raise EvobtError(f"task {self.job.task_name!r} failed in a Ray worker: {_cause(exc)}") from None
        except ray.exceptions.RayError as exc:
            raise EvobtError(f"Ray could not score a batch: {' '.join(str(exc).split())[:300]}") from None
        results = []
        for fitness, completed, node in outputs:
            self.nodes[node] += 1
            results.append((fitness, completed))
        return results

    def close(self) -> None:
        if self._remote is None:
            return
        self._remote = None
        if self._started_ray:
            import_ray().shutdown()

    def report(self) -> dict[str, Any]:
        return {"executor": "ray", "workers": self.size, "pieces_by_node": dict(sorted(self.nodes.items()))}


def _cause(exc: Exception) -> str:
    cause = getattr(exc, "cause", None) or exc
    text = " ".join(str(cause).split())
    return f"{type(cause).__name__}: {text}"[:300]
