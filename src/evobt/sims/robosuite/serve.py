"""robosuite's side of the process boundary: ``python -m evobt.sims.robosuite.serve``.

Reads one JSON request a line on stdin, writes one JSON answer a line on stdout, until
stdin closes. Whatever else writes to stdout (robosuite, numba) is sent to stderr, so the
protocol stays clean. Requests (``op``):

- ``episode``: ``tree`` (tokens), ``scenario``, ``faults``, ``delta``, ``state`` (the
  episode's random stream): the episode's outcome (:class:`.episode.Played`);
- ``filmstrip``: the same fields and ``path``: the episode played, its key frames saved;
- ``trace``: ``tree``, ``scenario``, ``faults``, ``seed``, ``episode``: episode ``episode``
  of ``seed`` tick by tick (:func:`evobt.sims.physics_trace.trace_physics`), as plain data;
- ``lift``: ``seed``: robosuite's own ``Lift`` task picked by Tiago's skills, with
  ``Lift``'s success and grasp checks (:mod:`.lift`);
- ``task_episode``: ``task`` (``module:NAME``, a task of the user's, made once and kept),
  ``path`` (the folder it is imported from), ``tree``, ``faults``, ``state``: the task's
  own ``score_episode`` (fitness, completed, time, ticks);
- ``drive``: ``mend``: how the base answers its commands (:mod:`.drive`);
- ``ping``: versions.

An error answers ``{"error": "..."}`` and the child goes on.
"""

from __future__ import annotations

import json
import os
import sys
import threading
import time
from typing import Any, TextIO


def _protocol_stdout() -> TextIO:
    """A private copy of stdout for the answers; file descriptor 1 then points at stderr."""
    answers = os.fdopen(os.dup(1), "w", buffering=1)
    os.dup2(2, 1)
    sys.stdout = sys.stderr
    return answers


_USER_TASKS: dict[str, Any] = {}


def _user_task(name: str, path: str) -> Any:
    if name not in _USER_TASKS:
        from evobt.tasks.registry import load_task

        if path not in sys.path:
            sys.path.insert(0, path)
        _USER_TASKS[name] = load_task(name, check=False)
    return _USER_TASKS[name]


def handle(request: dict[str, Any]) -> dict[str, Any]:
    op = request.get("op")
    if op == "ping":
        import mujoco

        from evobt.sims.robosuite.load import import_robosuite

        return {"robosuite": import_robosuite().__version__, "mujoco": mujoco.__version__}
    if op in ("episode", "filmstrip"):
        from evobt.rng import RandomStream
        from evobt.sims.robosuite.episode import robosuite_episode

        tree = tuple(request["tree"])
        stream = RandomStream(int(request["state"]))
        film = None
        if op == "filmstrip":
            from evobt.sims.mujoco.render import Filmstrip

            film = Filmstrip()
        played = robosuite_episode(tree, int(request["scenario"]), str(request["faults"]),
                                   float(request.get("delta", 0.0)), stream, film)
        if film is not None:
            film.save(request["path"])
        return played.as_dict()
    if op == "trace":
        from evobt.evaluate.trace_record import trace_to_data
        from evobt.sims.physics_trace import trace_physics
        from evobt.sims.robosuite.episode import play

        faults = str(request["faults"])
        trace = trace_physics(tuple(request["tree"]), int(request["scenario"]), faults, int(request["seed"]),
                              int(request["episode"]),
                              lambda tree, layout, stream, observe, wrap: play(tree, layout, faults, stream,
                                                                               observe, wrap),
                              "robosuite")
        return trace_to_data(trace)
    if op == "task_episode":
        from evobt.rng import RandomStream

        task = _user_task(str(request["task"]), str(request["path"]))
        stream = RandomStream(int(request["state"]))
        outcome = task.score_episode(tuple(request["tree"]), str(request["faults"]), stream)
        return {"fitness": outcome.fitness, "completed": outcome.completed, "time": outcome.time,
                "ticks": outcome.ticks}
    if op == "drive":
        from evobt.sims.robosuite.drive import drive_check

        return drive_check(bool(request.get("mend", True)))
    if op == "lift":
        from evobt.sims.robosuite.lift import scripted_lift

        return scripted_lift(int(request.get("seed", 0)))
    raise ValueError(f"unknown request {op!r}")


def _end_with_parent(parent: int, every_s: float = 1.0) -> None:
    """Exit once the evobt process that started this one is gone (killed, it closes no pipe
    until the episode under way ends, which may be minutes of physics)."""
    while os.getppid() == parent:
        time.sleep(every_s)
    os._exit(0)


def main() -> None:
    threading.Thread(target=_end_with_parent, args=(os.getppid(),), daemon=True).start()
    answers = _protocol_stdout()
    for line in sys.stdin:
        try:
            answer = handle(json.loads(line))
        except Exception as exc:  # the child reports every failure and serves on
            answer = {"error": f"{type(exc).__name__}: {' '.join(str(exc).split())}"}
        answers.write(json.dumps(answer) + "\n")
        answers.flush()


if __name__ == "__main__":
    main()
