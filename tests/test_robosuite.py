"""robosuite's Tiago behind evobt's process boundary: the shipped robot's faults mended,
the pick counted by robosuite's own Lift checks, episodes that repeat, errors in one line.

A few short episodes only (an episode of the whole task is a minute or two): the
detailed figures come from ``evobt transfer --sim robosuite`` (docs/transfer.md)."""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from evobt.cli import main
from evobt.errors import EvobtError
from evobt.export.trace_text import render_trace
from evobt.rng import RandomStream
from evobt.sims.mujoco.clock import CONTROL_DT
from evobt.sims.mujoco.goal import GOAL_TOLERANCE_M
from evobt.sims.robosuite.link import PYTHON_VARIABLE, Link, interpreter, shared_link
from evobt.sims.robosuite.spots import SPOT_OFFSETS_M, free_spot
from evobt.sims.robosuite.task import trace_robosuite
from evobt.sims.robosuite.tiago import BASE_ACCEL_MS2, BASE_TURN_ACCEL_RADS2, ramped
from evobt.tasks import load_task

pytestmark = pytest.mark.xdist_group("robosuite")


def test_robosuite_runs_in_its_own_interpreter_with_the_pinned_versions() -> None:
    assert shared_link().request(op="ping") == {"robosuite": "1.5.2", "mujoco": "3.3.7"}
    import mujoco

    assert mujoco.__version__ == "4.0.1"  # evobt's own simulator keeps its version


def test_tiagos_pick_lifts_the_cube_by_robosuites_own_checks() -> None:
    lifted = shared_link().request(op="lift", seed=0)
    assert lifted["success"] and lifted["grasp"]  # Lift._check_success and _check_grasp
    assert lifted["cube_rise_m"] > 0.1


def test_the_mends_let_tiagos_base_drive_turn_about_its_centre_and_go_where_it_faces() -> None:
    shipped = shared_link().request(op="drive", mend=False)
    assert shipped["forward_m"] < 0.01 and shipped["turned_rad"] < 0.1  # robosuite issue #704
    mended = shared_link().request(op="drive", mend=True)
    assert mended["forward_m"] == pytest.approx(0.6, abs=0.05)
    assert mended["turned_rad"] == pytest.approx(1.6, abs=0.1)
    assert mended["drift_while_turning_m"] < 0.03
    assert mended["second_forward_m"] == pytest.approx(0.3, abs=0.05)
    assert mended["drive_off_heading_rad"] < 0.05  # the controller's turned command cancelled


def test_an_episode_is_the_same_every_time_it_is_played() -> None:
    task = load_task("robosuite")
    tree = ("up",)
    first = task.score_episode(tree, "stoch3", RandomStream.for_episode(7, 0))
    again = task.score_episode(tree, "stoch3", RandomStream.for_episode(7, 0))
    assert first == again
    assert not first.completed and first.ticks > 0 and first.fitness < -300  # nothing moved: not completed


def test_a_traced_episode_is_the_played_one() -> None:
    tree = ("up",)
    outcome = load_task("robosuite").score_episode(tree, "stoch3", RandomStream.for_episode(7, 2))
    trace = trace_robosuite(tree, 1, "stoch3", 7, 2)
    assert trace.completed == outcome.completed and "robosuite" in trace.setting
    assert sum(len(play.ticks) for play in trace.plays) == outcome.ticks
    clocks = [tick.clock for tick in trace.plays[0].ticks]
    assert clocks == sorted(clocks) and clocks[-1] > 0
    assert "the root succeeded 2 ticks in a row" in render_trace(trace)


def test_the_base_command_is_ramped_as_a_drive_limits_it() -> None:
    step = BASE_ACCEL_MS2 * CONTROL_DT
    turn_step = BASE_TURN_ACCEL_RADS2 * CONTROL_DT
    assert ramped((0.0, 0.0, 0.0), (0.3, -0.2, 0.8)) == pytest.approx((step, -step, turn_step))
    assert ramped((0.3, 0.0, 0.8), (0.3, 0.0, 0.0)) == pytest.approx((0.3, 0.0, 0.8 - turn_step))
    assert ramped((0.3, 0.0, 0.1), (0.31, 0.0, 0.0)) == pytest.approx((0.31, 0.0, 0.0))  # near: reached


def test_a_place_sets_its_cube_beside_the_cubes_seen_at_the_goal() -> None:
    goal = (0.55, -0.22)
    assert free_spot(goal, []) == goal
    beside = free_spot(goal, [goal])
    assert math.dist(beside, goal) == pytest.approx(0.07) and math.dist(beside, goal) < GOAL_TOLERANCE_M
    taken = [(goal[0] + dx, goal[1] + dy) for dx, dy in SPOT_OFFSETS_M]
    assert free_spot(goal, taken) == goal  # nowhere free: the aim, as the skill had it


def test_a_request_that_fails_is_one_line_and_the_child_serves_on() -> None:
    link = shared_link()
    with pytest.raises(EvobtError, match="robosuite: ValueError: unknown request 'walk'"):
        link.request(op="walk")
    with pytest.raises(EvobtError, match="KeyError"):
        link.request(op="episode", tree=["jump"], scenario=1, faults="deterministic", state=1)
    assert link.request(op="ping")["robosuite"] == "1.5.2"


def test_a_child_that_dies_is_reported_not_hung_on() -> None:
    link = Link()
    link.process.kill()
    link.process.wait()
    with pytest.raises(EvobtError, match="robosuite's process ended"):
        link.request(op="ping")
    link.close()


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"


def test_a_child_ends_soon_after_its_evobt_process_is_killed_mid_episode() -> None:
    script = ("from evobt.sims.robosuite.link import Link\n"
              "link = Link()\nprint(link.process.pid, flush=True)\n"
              "link.request(op='episode', tree=['s(', 'up', 'down', ')'], scenario=1,"
              " faults='deterministic', state=1)\n")  # a tree that runs to its 400th tick
    parent = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert parent.stdout is not None
    child = int(parent.stdout.readline())
    time.sleep(2.0)  # the episode's request is on its way or under way
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 10.0
    while _running(child) and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not _running(child)


def test_a_missing_interpreter_is_a_one_line_error(monkeypatch: pytest.MonkeyPatch, tmp_path) -> None:
    monkeypatch.setenv(PYTHON_VARIABLE, str(tmp_path / "python"))
    with pytest.raises(EvobtError, match="no such interpreter"):
        interpreter()
    done = subprocess.run([sys.executable, "-m", "evobt", "evaluate", "--task", "robosuite", "--episodes", "1", "up"],
                          capture_output=True, text=True, env={**os.environ, PYTHON_VARIABLE: str(tmp_path / "py")})
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "no such interpreter" in done.stderr


def test_transfer_reports_robosuite_beside_the_state_machine() -> None:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed):  # in this process: its robosuite child is started already
        assert main(["transfer", "--sim", "robosuite", "--episodes", "1", "--json", "up"]) == 0
    report = json.loads(printed.getvalue())
    assert set(report) == {"robosuite", "state_machine", "episodes"}
    assert report["robosuite"]["success_rate"] == report["state_machine"]["success_rate"] == 0.0
    assert set(report["robosuite"]) == set(report["state_machine"])
