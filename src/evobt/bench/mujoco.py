"""The physics rows of ``evobt bench``: episodes/s of a whole ``evobt evaluate --task mujoco``
(or ``--task robosuite``) process.

Fig. 1 on episodes ``0 .. N-1`` of seed 0, start-up (MuJoCo's import, robosuite's process
and scene) counted, as a user or a worker process pays it. Without the simulator
installed the row says so.
"""

from __future__ import annotations

import importlib.util
import subprocess

from evobt.bench.measure import Timing, evobt_command, median_time
from evobt.bench.trees import FIG1
from evobt.errors import EvobtError

LEVELS = ("deterministic", "stoch3")


def mujoco_installed() -> bool:
    return importlib.util.find_spec("mujoco") is not None


def robosuite_installed() -> bool:
    from evobt.sims.robosuite.link import interpreter

    try:
        interpreter()
    except EvobtError:
        return False
    return True


def mujoco_timing(faults: str, episodes: int, repeats: int, task: str = "mujoco") -> Timing:
    """Median wall time of whole processes scoring Fig. 1 on ``episodes`` episodes of ``task``."""
    command = [*evobt_command(), "evaluate", "--task", task, "--faults", faults, "--episodes", str(episodes),
               "--json", FIG1]
    return Timing(episodes, median_time(lambda: _evaluate(command, task), repeats), repeats)


def _evaluate(command: list[str], task: str) -> None:
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise EvobtError(f"evobt evaluate --task {task} failed: {done.stderr.strip()[-300:]}")


def mujoco_rows(timings: dict[str, Timing], episodes: int, task: str = "mujoco") -> list[tuple[str, ...]]:
    """(measurement, deterministic, stoch3): episodes/s with the seconds per episode."""
    label = f"`evobt evaluate --task {task}` process, Fig. 1, {episodes} episodes: episodes/s (s per episode)"
    if not timings:
        return [(label, *(f"{task} not installed" for _ in LEVELS))]
    return [(label, *(f"{timings[lv].rate:.2f} ({timings[lv].seconds / timings[lv].work:.2f})" for lv in LEVELS))]
