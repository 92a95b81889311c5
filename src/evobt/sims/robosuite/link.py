"""The process boundary to robosuite: its own interpreter, started and stopped by evobt.

robosuite 1.5.2 needs MuJoCo 3.x (it fails at reset on 4.x), while evobt's own MuJoCo
simulator is pinned to 4.0.1, whose results are published. So robosuite runs in an
interpreter of its own (``.venv-robosuite``, made by ``make install`` from
``requirements/robosuite.txt``, every version pinned), with evobt's source on its path
and none of the main environment's packages. Each evobt process that plays robosuite
episodes (a run's worker, a Ray task) starts one such child on first use, sends it one
JSON request a line on stdin and reads one JSON answer a line on stdout; the child ends
when its stdin closes, and at exit evobt closes it.

The interpreter is ``$EVOBT_ROBOSUITE_PYTHON`` if set, else ``.venv-robosuite/bin/python``
beside the environment evobt runs in.

A task of your own runs there too: :func:`play_in_robosuite` has the child score an episode
with a task class of yours (``module:NAME``, made once per child), so a detailed task in
robosuite is a task in the main interpreter whose ``score_episode`` calls it
(docs/tasks.md, "A detailed task in robosuite").
"""

from __future__ import annotations

import atexit
import hashlib
import importlib.util
import json
import os
import subprocess
import sys
import tempfile
import threading
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome

PYTHON_VARIABLE = "EVOBT_ROBOSUITE_PYTHON"
VENV_NAME = ".venv-robosuite"
STDERR_TAIL = 400


def interpreter() -> Path:
    """robosuite's interpreter, or a one-line error that says how to get one."""
    named = os.environ.get(PYTHON_VARIABLE)
    if named:
        path = Path(named)
        if not path.exists():
            raise EvobtError(f"{PYTHON_VARIABLE}={named}: no such interpreter")
        return path
    path = Path(sys.prefix).parent / VENV_NAME / "bin" / "python"
    if not path.exists():
        raise EvobtError(f"robosuite is not installed: 'make install' makes its interpreter ({path}), "
                         f"or set {PYTHON_VARIABLE}")
    return path


def _source_path() -> Path:
    """A folder holding only evobt's package (a link to it), for the child's path: the main
    environment's site-packages, with its MuJoCo 4, must stay out of the child."""
    package = Path(__file__).resolve().parents[2]
    digest = hashlib.sha256(str(package).encode()).hexdigest()[:12]
    folder = Path(tempfile.gettempdir()) / f"evobt-robosuite-path-{os.getuid()}-{digest}"
    folder.mkdir(exist_ok=True)
    link = folder / "evobt"
    if not link.is_symlink() or link.resolve() != package:
        temporary = folder / f"evobt.{os.getpid()}"
        temporary.unlink(missing_ok=True)
        temporary.symlink_to(package, target_is_directory=True)
        temporary.replace(link)
    return folder


class Link:
    """One robosuite child process and its pipe."""

    def __init__(self) -> None:
        environment = {key: value for key, value in os.environ.items() if not key.startswith("PYTHON")}
        environment["PYTHONPATH"] = str(_source_path())
        environment.setdefault("MUJOCO_GL", "egl")
        self._errors = tempfile.TemporaryFile()  # noqa: SIM115  # lives as long as the child
        self.process = subprocess.Popen(
            [str(interpreter()), "-u", "-m", "evobt.sims.robosuite.serve"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=self._errors, env=environment, text=True,
        )
        self._lock = threading.Lock()

    def request(self, **fields: Any) -> dict[str, Any]:
        """Send one request and wait for its answer; a child's error is a one-line EvobtError."""
        with self._lock:
            assert self.process.stdin is not None and self.process.stdout is not None
            try:
                self.process.stdin.write(json.dumps(fields) + "\n")
                self.process.stdin.flush()
                line = self.process.stdout.readline()
            except (BrokenPipeError, OSError):
                line = ""
            if not line:
                raise EvobtError(f"robosuite's process ended: {self._stderr_tail()}")
            answer = json.loads(line)
        if "error" in answer:
            raise EvobtError(f"robosuite: {answer['error']}")
        return answer

    def _stderr_tail(self) -> str:
        self.process.poll()
        self._errors.seek(0)
        text = self._errors.read().decode(errors="replace").strip()
        return " ".join(text[-STDERR_TAIL:].split()) or f"exit code {self.process.returncode}"

    def close(self) -> None:
        if self.process.poll() is None:
            assert self.process.stdin is not None
            self.process.stdin.close()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
        self._errors.close()


_shared: Link | None = None
_shared_pid = -1


def shared_link() -> Link:
    """This process's child (started on first use; a forked process starts its own)."""
    global _shared, _shared_pid
    if _shared is None or _shared_pid != os.getpid() or _shared.process.poll() is not None:
        _shared, _shared_pid = Link(), os.getpid()
    return _shared


def close_shared_link() -> None:
    global _shared
    if _shared is not None and _shared_pid == os.getpid():
        _shared.close()
    _shared = None


atexit.register(close_shared_link)


def _module_root(module: str) -> str:
    """The folder that ``module`` is imported from here, for the child's path (found without
    running the module, which imports robosuite)."""
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError) as exc:
        raise EvobtError(f"cannot find module {module!r}: {' '.join(str(exc).split())}") from None
    if spec is None or spec.origin is None:
        raise EvobtError(f"cannot find module {module!r} (robosuite's interpreter imports it from its file)")
    root = Path(spec.origin).resolve().parent
    for _ in range(module.count(".") + (Path(spec.origin).name == "__init__.py")):
        root = root.parent
    return str(root)


def play_in_robosuite(task: str, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
    """One episode of ``tree`` scored in robosuite's interpreter by ``task`` (``module:NAME``,
    a task class of your own, or a task, made there once), drawing from ``stream``."""
    module, _, name = task.partition(":")
    if not module or not name:
        raise EvobtError(f"a robosuite task is named 'module:NAME', not {task!r}")
    played = shared_link().request(op="task_episode", task=task, path=_module_root(module), tree=list(tree),
                                   faults=faults, state=stream.state)
    return EpisodeOutcome(float(played["fitness"]), bool(played["completed"]), float(played["time"]),
                          int(played["ticks"]))
