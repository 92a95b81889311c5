"""Reliability: random input never gives a traceback; faults in workers and disks are survived."""

from __future__ import annotations

import contextlib
import json
import os
import resource
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from evobt.errors import EvobtError
from evobt.gp.config import make_config
from evobt.gp.search import SearchState
from evobt.learn.session import LearningSession, RunFolder
from evobt.tasks.pickplace.behaviors import VOCABULARY
from support import run_cli

TOKENS = [*VOCABULARY.leaves, "s(", "f(", ")", "x?", "", "[", "]", '"', "{"]


def assert_clean(code: int, stderr: str) -> None:
    assert code in (0, 2), (code, stderr)
    assert "Traceback" not in stderr
    if code == 2:
        lines = stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("error:"), stderr


@settings(max_examples=150, deadline=None)
@given(st.lists(st.sampled_from(TOKENS), max_size=20))
def test_random_token_lists_never_crash_evaluate(tokens: list[str]) -> None:
    assert_clean(*run_cli("evaluate", " ".join(tokens) or " ", "--episodes", "1"))
    assert_clean(*run_cli("evaluate", json.dumps(tokens), "--episodes", "1", "--check"))


@settings(max_examples=100, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.binary(max_size=300))
def test_random_bytes_never_crash_the_file_readers(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "input"
    path.write_bytes(data)
    assert_clean(*run_cli("evaluate", "--input", str(path), "--episodes", "1"))
    assert_clean(*run_cli("import", str(path)))
    assert_clean(*run_cli("learn", "--config", str(path), "--generations", "1", "--out", str(tmp_path / "never")))
    assert not (tmp_path / "never").exists() or (tmp_path / "never" / "config.toml").exists()
    assert_clean(*run_cli("learn", "--init", str(path), "--generations", "1", "--out", str(tmp_path / "init")))
    assert not (tmp_path / "init").exists() or (tmp_path / "init" / "config.toml").exists()


CONFIG_VALUES = st.one_of(
    st.integers(-10, 10**6), st.floats(allow_nan=True), st.text(max_size=8), st.booleans(),
    st.lists(st.integers(), max_size=2), st.lists(st.sampled_from(["f( up down )", "up", "s( s( up ) )", "[", "x"])),
)
CONFIG_KEYS = st.sampled_from(
    ["scenario", "faults", "pool", "delta", "seed", "generations", "population", "p_add", "p_delete", "p_change",
     "crossover_fraction", "mutation_fraction", "elite_fraction", "preset", "task", "reevaluate", "initial_trees",
     "bogus_key"]
)


@settings(max_examples=300, deadline=None)
@given(st.dictionaries(CONFIG_KEYS, CONFIG_VALUES, max_size=4))
@example({"scenario": [], "faults": 0, "task": "0"})  # a list is no scenario, for a task by name too
def test_random_configurations_are_accepted_or_refused_in_words(values: dict) -> None:
    try:
        make_config(values)
    except EvobtError as exc:
        assert str(exc) and "\n" not in str(exc)


def test_a_damaged_genome_file_is_detected(tmp_path: Path) -> None:
    """A bit changed in the first block of genomes.bin: no snapshot matches it any more."""
    folder = tmp_path / "run"
    config = make_config({"faults": "deterministic", "generations": 30})

    def stop(state: SearchState) -> None:
        if state.generation == 25:
            raise KeyboardInterrupt

    session = LearningSession(config, RunFolder(folder), quiet=True, checkpoint_generations=10, on_generation=stop)
    with pytest.raises(KeyboardInterrupt):
        session.run(session.start_new())
    genomes = folder / "checkpoint" / "genomes.bin"
    data = bytearray(genomes.read_bytes())
    data[10] ^= 0x01
    genomes.write_bytes(bytes(data))
    code, stderr = run_cli("learn", "--resume", str(folder))
    assert code == 2 and "no usable checkpoint" in stderr
    assert "checkpoint.json does not match genomes.bin; checkpoint.prev.json does not match genomes.bin" in stderr


def _limited_file_size(limit: int):
    def apply() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    return apply


def test_a_full_disk_is_a_one_line_error_and_the_last_checkpoint_survives(tmp_path: Path) -> None:
    """Files may not grow past 60 kB (as on a full disk): the run stops with one error line,
    its newest checkpoint still intact, and resumes to the end once there is room."""
    folder = tmp_path / "run"
    command = [sys.executable, "-m", "evobt", "learn", "--faults", "deterministic", "--generations", "400",
               "--out", str(folder), "--quiet", "--checkpoint-every", "5"]
    result = subprocess.run(command, capture_output=True, text=True, preexec_fn=_limited_file_size(60_000),
                            check=False, timeout=300)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("error: cannot write") and len(result.stderr.strip().splitlines()) == 1
    code, stderr = run_cli("learn", "--resume", str(folder), "--quiet")
    assert code == 0, stderr
    uninterrupted = tmp_path / "uninterrupted"
    assert run_cli("learn", "--faults", "deterministic", "--generations", "400", "--out", str(uninterrupted),
                   "--quiet")[0] == 0
    assert (folder / "log.csv").read_text().count("\n") == (uninterrupted / "log.csv").read_text().count("\n") > 200


def _children(pid: int) -> list[int]:
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            with contextlib.suppress(OSError, IndexError):
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
                if int(fields[1]) == pid:
                    found.append(int(entry.name))
    return found


def test_an_experiment_survives_a_worker_killed_mid_run(tmp_path: Path) -> None:
    args = ["experiment", "safety", "--runs", "2", "--generations", "400", "--final-episodes", "20", "--quiet"]
    clean = tmp_path / "clean"
    assert subprocess.run([sys.executable, "-m", "evobt", *args, "--jobs", "2", "--out", str(clean)],
                          check=False).returncode == 0
    hurt = tmp_path / "hurt"
    process = subprocess.Popen([sys.executable, "-m", "evobt", *args, "--jobs", "2", "--out", str(hurt)])
    deadline = time.monotonic() + 120
    while not list(hurt.glob("*/run-*/checkpoint/checkpoint.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    workers = [pid for pid in _children(process.pid) if b"multiprocessing" in Path(f"/proc/{pid}/cmdline").read_bytes()]
    if not workers:
        process.wait(timeout=300)
        pytest.skip("the experiment finished before a worker could be killed")
    os.kill(max(workers), signal.SIGKILL)
    assert process.wait(timeout=300) == 0
    for final in sorted(clean.glob("*/run-*/best.json")):
        twin = hurt / final.relative_to(clean)
        assert twin.read_text() == final.read_text()
        assert twin.with_name("final.json").read_text() == final.with_name("final.json").read_text()
    assert (hurt / "curves.csv").read_text() == (clean / "curves.csv").read_text()


def test_an_experiment_killed_three_times_then_run_again_matches(tmp_path: Path) -> None:
    """SIGKILL to the whole experiment (its process group, workers included) at three
    moments; running the same command again finishes with the results of a clean run."""
    args = ["experiment", "safety", "--runs", "2", "--generations", "1500", "--final-episodes", "20", "--quiet",
            "--jobs", "2"]
    clean = tmp_path / "clean"
    assert subprocess.run([sys.executable, "-m", "evobt", *args, "--out", str(clean)], check=False).returncode == 0
    hurt = tmp_path / "hurt"
    for delay in (1.5, 2.5, 3.5):
        process = subprocess.Popen([sys.executable, "-m", "evobt", *args, "--out", str(hurt)], start_new_session=True)
        time.sleep(delay)
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()
    assert subprocess.run([sys.executable, "-m", "evobt", *args, "--out", str(hurt)], check=False).returncode == 0
    assert (hurt / "curves.csv").read_text() == (clean / "curves.csv").read_text()
    for best in sorted(clean.glob("*/run-*/best.json")):
        assert (hurt / best.relative_to(clean)).read_text() == best.read_text()
