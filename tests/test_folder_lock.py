"""One writer per folder: a run or experiment folder in use refuses a second writer, until its holder dies."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.experiments.runs import RunSpec, execute_run
from evobt.learn.lock import LOCK_NAME, folder_lock


def evobt(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "evobt", *args], capture_output=True, text=True, timeout=timeout, check=False
    )


def wait_for(path: Path, process: subprocess.Popen[bytes], seconds: float = 120) -> None:
    deadline = time.monotonic() + seconds
    while not path.exists():
        assert process.poll() is None, "the first writer ended before the test could use its folder"
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.02)


def assert_refused_by(result: subprocess.CompletedProcess[str], pid: int) -> None:
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), result.stderr
    assert f"in use by pid {pid} " in lines[0] and "evobt" in lines[0]


def test_a_second_lock_is_refused_naming_the_holder_and_the_lock_file_goes_with_the_lock(tmp_path: Path) -> None:
    folder = tmp_path / "new" / "run"
    with folder_lock(folder):
        assert f"pid {os.getpid()} " in (folder / LOCK_NAME).read_text()
        with pytest.raises(EvobtError, match=f"in use by pid {os.getpid()} "), folder_lock(folder):
            pass
    assert list(folder.iterdir()) == []
    with folder_lock(folder):
        pass


def test_a_lock_file_left_by_a_dead_process_does_not_block(tmp_path: Path) -> None:
    (tmp_path / LOCK_NAME).write_text("pid 1 on elsewhere (evobt learn)\n")
    with folder_lock(tmp_path):
        assert f"pid {os.getpid()} " in (tmp_path / LOCK_NAME).read_text()


def test_a_second_resume_is_refused_while_the_first_runs_and_works_at_once_after_sigkill(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    first = subprocess.Popen(
        [sys.executable, "-m", "evobt", "learn", "--faults", "stoch3", "--generations", "3000", "--seed", "5",
         "--engine", "reference", "--checkpoint-every", "10", "--quiet", "--out", str(folder)],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    try:
        wait_for(folder / "checkpoint" / "checkpoint.json", first)
        assert_refused_by(evobt("learn", "--resume", str(folder), "--quiet"), first.pid)
        assert_refused_by(evobt("learn", "--out", str(folder), "--generations", "5", "--quiet"), first.pid)
        assert first.poll() is None
    finally:
        first.kill()
        first.wait()
    result = evobt("learn", "--resume", str(folder), "--quiet")
    assert result.returncode == 0, result.stderr
    assert json.loads((folder / "meta.json").read_text())["status"] == "finished"
    assert not (folder / LOCK_NAME).exists()


def test_an_experiment_folder_in_use_is_refused_and_runs_again_at_once_after_sigkill(tmp_path: Path) -> None:
    """Only the experiment's own process is killed: its workers end with it, so that none
    still holds (or writes) a run folder when the experiment is run again."""
    folder = tmp_path / "exp"
    command = ["experiment", "safety", "--runs", "2", "--generations", "2000", "--final-episodes", "20", "--jobs",
               "2", "--quiet", "--out", str(folder)]
    first = subprocess.Popen([sys.executable, "-m", "evobt", *command], start_new_session=True)
    try:
        wait_for(folder / "delta0" / "run-1" / "checkpoint" / "checkpoint.json", first)
        assert_refused_by(evobt(*command), first.pid)
        os.kill(first.pid, signal.SIGKILL)
        first.wait()
        result = evobt(*command)
        assert result.returncode == 0, result.stderr
    finally:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(first.pid, signal.SIGKILL)
    assert (folder / "summary.md").exists() and not (folder / LOCK_NAME).exists()
    assert len(list(folder.glob("*/run-*/final.json"))) == 4


def test_an_experiment_does_not_remove_a_run_folder_that_another_process_writes(tmp_path: Path) -> None:
    folder = tmp_path / "delta0" / "run-1"
    folder.mkdir(parents=True)
    (folder / "config.toml").write_text("seed = 1\n")
    with folder_lock(folder):
        outcome = execute_run(RunSpec("delta0", 1, {"generations": 5}, str(folder)))
    assert "in use by pid" in outcome.error
    assert (folder / "config.toml").read_text() == "seed = 1\n"
