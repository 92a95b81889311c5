"""A real Ray cluster of two nodes started on this machine with ``ray start``: an
experiment reaches it by its address (and a private instance beside it without one);
one learning run puts work on both nodes, and a Ray worker and a node that go away
mid-run change nothing (the last test, since it takes a node away).

The head node's health checks are quickened (environment variables of ``ray start``) so
that a dead node is noticed in about a second instead of half a minute.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from evobt.gp.config import make_config
from evobt.learn import learn
from test_workers import SMALL, results, wait_for_generations

pytestmark = pytest.mark.xdist_group("ray")  # `ray stop` ends every Ray process of this machine
RAY = Path(sys.executable).with_name("ray")
LONGER = {**SMALL, "generations": 35}
QUICK_HEALTH = {"RAY_health_check_period_ms": "200", "RAY_health_check_timeout_ms": "500",
                "RAY_health_check_failure_threshold": "3", "RAY_health_check_initial_delay_ms": "0"}


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def raylets() -> dict[int, str]:
    """The pid and command line of every raylet (one per node) on this machine."""
    found = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                command = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if "raylet/raylet " in command:
                found[int(entry.name)] = command
    return found


@pytest.fixture(scope="module")
def cluster() -> Iterator[tuple[str, int]]:
    """A head node and one more node, one CPU each; yields the address and the second node's raylet."""
    pytest.importorskip("ray")
    port = free_port()
    folder = tempfile.mkdtemp(prefix="ray", dir="/tmp")  # short: Ray's socket paths must fit
    environment = {**os.environ, **QUICK_HEALTH, "RAY_USAGE_STATS_ENABLED": "0"}
    common = ["--num-cpus", "1", "--node-ip-address", "127.0.0.1"]
    try:
        subprocess.run([str(RAY), "start", "--head", "--port", str(port), "--include-dashboard=false",
                        "--temp-dir", folder, *common], check=True, capture_output=True, timeout=120, env=environment)
        head = set(raylets())
        subprocess.run([str(RAY), "start", "--address", f"127.0.0.1:{port}", *common],
                       check=True, capture_output=True, timeout=120, env=environment)
        (second,) = set(raylets()) - head
        yield f"127.0.0.1:{port}", second
    finally:
        subprocess.run([str(RAY), "stop", "--force"], check=False, capture_output=True, timeout=120)
        shutil.rmtree(folder, ignore_errors=True)


@pytest.fixture(scope="module")
def one_process(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("ray") / "one"
    learn(make_config({**LONGER, "workers": 1}), folder, quiet=True)
    return folder


def start_on(cluster_address: str, folder: Path) -> subprocess.Popen[str]:
    config = folder.with_suffix(".toml")
    config.write_text("".join(f"{key} = {json.dumps(value)}\n" for key, value in LONGER.items()))
    return subprocess.Popen(
        [sys.executable, "-m", "evobt", "learn", "--config", str(config), "--out", str(folder), "--quiet",
         "--executor", "ray", "--ray-address", cluster_address],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )


def test_an_experiment_runs_on_the_cluster_and_privately_beside_it(cluster: tuple[str, int], tmp_path: Path) -> None:
    """With ``ray start`` running, --ray-address reaches it, and no address still means a private instance."""
    from evobt.experiments import experiment, run_experiment
    from test_experiments import TINY, results

    run_experiment(experiment("safety"), tmp_path / "one", jobs=1, **TINY)
    run_experiment(experiment("safety"), tmp_path / "cluster", jobs=2, executor="ray", ray_address=cluster[0], **TINY)
    run_experiment(experiment("safety"), tmp_path / "private", jobs=2, executor="ray", **TINY)
    assert results(tmp_path / "cluster") == results(tmp_path / "one") == results(tmp_path / "private")


def kill_a_ray_worker() -> bool:
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if (entry / "cmdline").read_bytes().startswith(b"ray::score_piece"):
                    os.kill(int(entry.name), signal.SIGKILL)
                    return True
            except OSError:
                continue
    return False


def kill_node(raylet: int) -> None:
    """The node's raylet and every process it started (its Ray workers among them)."""
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                parent = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, ValueError):
                continue
            if parent == raylet:
                os.kill(int(entry.name), signal.SIGKILL)
    os.kill(raylet, signal.SIGKILL)


def test_two_nodes_share_a_run_and_losing_a_worker_then_a_node_changes_nothing(
    cluster: tuple[str, int], one_process: Path, tmp_path: Path
) -> None:
    """One run (a cluster takes long to start): both nodes work on it; then, mid-run, a Ray
    worker process is killed, and later the second node goes away, raylet and workers.
    Ray runs their pieces again on what is left, and the run is that of one process."""
    address, raylet = cluster
    folder = tmp_path / "run"
    process = start_on(address, folder)
    wait_for_generations(folder, 3, process)
    deadline = time.monotonic() + 30
    while not kill_a_ray_worker():
        assert time.monotonic() < deadline, "no Ray worker was scoring"
    wait_for_generations(folder, 12, process)
    kill_node(raylet)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    assert results(folder) == results(one_process)
    spread = json.loads((folder / "meta.json").read_text())["workers"]
    assert spread["executor"] == "ray" and len(spread["pieces_by_node"]) == 2
    assert min(spread["pieces_by_node"].values()) > 0
