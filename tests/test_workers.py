"""One run on many workers: the same run for any number of workers, a worker killed
mid-run replaced, Ctrl-C with workers, and tasks that cannot reach the workers.

Ray's executor (a cluster of two nodes, a Ray worker and a node that go away) is in
``test_workers_ray.py``.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
import tomllib
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.evaluate.jobs import deal
from evobt.evaluate.workers import WorkerScorer, make_run_scorer
from evobt.gp.config import EXECUTION_FIELDS, make_config
from evobt.learn import learn
from support import comparable

SMALL = {
    "task": "bricks", "faults": "noisy", "generations": 15, "seed": 5, "islands": 2, "select_episodes": 200,
    "confirm_episodes": 200, "final_episodes": 100, "polish_screen": 50, "polish_check": 400, "tidy_episodes": 300,
}
"""A short default-search run of a Python task: every batch big enough to send, polishing included."""


def results(folder: Path) -> dict[str, object]:
    """What a run gives: its folder, without the record of how many workers it had."""
    kept = comparable(folder)
    config = tomllib.loads(str(kept.pop("config.toml")))
    snapshot = kept.pop("snapshot")
    for name in EXECUTION_FIELDS:
        config.pop(name, None)
        snapshot["config"].pop(name, None)
    return {**kept, "config": config, "snapshot": snapshot}


@pytest.fixture(scope="module")
def one_process(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("workers") / "one"
    learn(make_config({**SMALL, "workers": 1}), folder, quiet=True)
    return folder


def evobt_learn(folder: Path, *args: str) -> subprocess.Popen[str]:
    config = folder.with_suffix(".toml")
    config.write_text("".join(f"{key} = {json.dumps(value)}\n" for key, value in SMALL.items()))
    return subprocess.Popen(
        [sys.executable, "-m", "evobt", "learn", "--config", str(config), "--out", str(folder), "--quiet", *args],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )


def workers_of(pid: int) -> list[int]:
    """The worker processes of the run in process ``pid`` (not the tracker that spawning starts)."""
    found = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid and b"spawn_main" in (entry / "cmdline").read_bytes():
                found.append(int(entry.name))
    return found


def wait_for_generations(folder: Path, rows: int, process: subprocess.Popen[str]) -> None:
    deadline = time.monotonic() + 120
    log = folder / "log.csv"
    while time.monotonic() < deadline and process.poll() is None:
        if log.exists() and len(log.read_text().splitlines()) > rows:
            return
        time.sleep(0.02)
    raise AssertionError(f"the run did not reach generation {rows}")


def test_a_batch_is_dealt_into_shares_that_cover_it_once() -> None:
    assert deal(100, 8) == [range(k, 100, 6) for k in range(6)]  # at least 16 requests a share
    assert deal(10, 8) == [range(0, 10, 1)]
    assert deal(5, 8, smallest=1) == [range(k, 5, 5) for k in range(5)]
    shares = deal(1000, 7)
    assert sorted(k for share in shares for k in share) == list(range(1000))
    assert max(map(len, shares)) - min(map(len, shares)) <= 1


def test_two_workers_give_the_run_of_one_process(one_process: Path, tmp_path: Path) -> None:
    folder = tmp_path / "two"
    learn(make_config({**SMALL, "workers": 2}), folder, quiet=True)
    assert results(folder) == results(one_process)
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["workers"]["executor"] == "local" and meta["workers"]["workers"] == 2
    assert meta["workers"]["batches_sent"] > 0 and "workers" not in json.loads((one_process / "meta.json").read_text())


def test_a_worker_killed_mid_run_is_replaced_and_the_run_is_unchanged(one_process: Path, tmp_path: Path) -> None:
    folder = tmp_path / "killed"
    process = evobt_learn(folder, "--workers", "2")
    wait_for_generations(folder, 3, process)
    workers = workers_of(process.pid)
    assert len(workers) == 1  # two workers: the run's own process and one helper
    os.kill(workers[0], signal.SIGKILL)
    _, stderr = process.communicate(timeout=180)
    assert process.returncode == 0, stderr
    assert results(folder) == results(one_process)
    assert json.loads((folder / "meta.json").read_text())["workers"]["worker_restarts"] >= 1


def test_ctrl_c_stops_every_worker_and_resume_continues_exactly(one_process: Path, tmp_path: Path) -> None:
    folder = tmp_path / "interrupted"
    process = evobt_learn(folder, "--workers", "2")
    wait_for_generations(folder, 3, process)
    workers = workers_of(process.pid)
    os.killpg(process.pid, signal.SIGINT)  # as a terminal does: the whole process group
    _, stderr = process.communicate(timeout=120)
    assert process.returncode == 130 and "Traceback" not in stderr, stderr
    assert len(workers) == 1 and not any(Path(f"/proc/{pid}").exists() for pid in workers)
    assert json.loads((folder / "meta.json").read_text())["status"] == "interrupted"
    resumed = subprocess.run(
        [sys.executable, "-m", "evobt", "learn", "--resume", str(folder), "--quiet", "--workers", "1"],
        capture_output=True, text=True, timeout=180, check=False,
    )
    assert resumed.returncode == 0, resumed.stderr
    assert results(folder) == results(one_process)


def test_a_resumed_run_may_change_its_workers_only(one_process: Path) -> None:
    from evobt.learn import resume

    with pytest.raises(EvobtError, match="may change only workers, executor, ray_address, not seed"):
        resume(one_process, execution={"seed": 3})


UNSENDABLE = """
import sys, threading
from pathlib import Path
from evobt.tasks.bricks import BricksTask

class Locked(BricksTask):
    def __init__(self):
        super().__init__()
        self.lock = threading.Lock()  # cannot be pickled

if __name__ == "__main__":
    from evobt.errors import EvobtError
    from evobt.gp.config import make_config
    from evobt.learn import learn
    sys.modules["__main__"].Locked = Locked
    try:
        learn(make_config({"task": "__main__:Locked", "faults": "noisy", "workers": 2}), Path(sys.argv[1]), quiet=True)
    except EvobtError as exc:
        print(f"error: {exc}")
"""


def test_a_task_that_reaches_no_worker_stops_before_any_work(tmp_path: Path) -> None:
    """Defined in a script given on the command line (not a file a worker can import) and
    holding a lock (so it cannot be pickled): it can reach no worker process."""
    folder = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(UNSENDABLE), str(folder)],
        capture_output=True, text=True, timeout=120, check=False,
    )
    assert result.stdout.startswith("error: task '__main__:Locked' cannot be loaded in a worker process"), (
        result.stdout + result.stderr
    )
    assert "\n" not in result.stdout.strip() and not (folder / "config.toml").exists()


def test_a_task_without_a_module_name_must_pickle() -> None:
    config = make_config({"task": "bricks", "faults": "noisy", "workers": 2})
    task = config.load_task()
    task.lock = __import__("threading").Lock()
    try:
        with pytest.raises(EvobtError, match="task 'bricks' cannot reach worker processes: it cannot be pickled"):
            make_run_scorer(config, task)
    finally:
        del task.lock


def test_a_task_that_fails_in_a_worker_is_one_line(tmp_path: Path) -> None:
    module = tmp_path / "failing_task.py"
    module.write_text(textwrap.dedent("""
        from evobt.tasks.bricks import BricksTask

        class Failing(BricksTask):
            def outcome(self, world, tree, ticks):
                raise ZeroDivisionError("no tower here")
    """))
    sys.path.insert(0, str(tmp_path))  # the workers are given this process's path
    try:
        from failing_task import Failing  # type: ignore[import-not-found]

        scorer = make_run_scorer(make_config({"task": "bricks", "faults": "noisy", "workers": 2}), Failing())
        assert isinstance(scorer, WorkerScorer)
        with pytest.raises(EvobtError, match="failed in a worker process: ZeroDivisionError: no tower here"):
            scorer.send([("pick_blue",)] * 40, list(range(40)))
        scorer.workers.close()
    finally:
        sys.path.remove(str(tmp_path))


def test_workers_that_cannot_start_when_a_batch_calls_for_them_leave_the_batch_at_home() -> None:
    """Workers of the compiled evaluator start only for a large batch, mid-run: if they cannot
    (here, a task no worker can load), the run's own process scores it and meta.json says why."""
    from evobt.evaluate.jobs import ScoringJob
    from evobt.evaluate.scoring import make_task_scorer
    from evobt.evaluate.workers import Workers
    from evobt.tasks.pickplace.task import PickPlaceTask

    task = PickPlaceTask(1)
    local = make_task_scorer(task, "stoch3", 3)
    job = ScoringJob("no_such_module:Task", None, "auto")
    scorer = WorkerScorer(local, ("stoch3", 3), Workers(job, 2), seconds_per_episode=1.0)
    trees = [("localise",)] * 40
    assert scorer(trees, list(range(40))) == tuple(map(list, local(trees, list(range(40)))))
    assert "cannot be loaded in a worker process" in scorer.report()["unusable"]
    assert scorer.home_batches == 1 and scorer.sent_batches == 0


DYING_ONCE = """
import os
from pathlib import Path
from evobt.tasks.bricks import BricksTask

class DiesOnce(BricksTask):
    '''Kills the first helper process that scores an episode (the marker file says it has happened).'''

    def __init__(self, marker, parent):
        super().__init__()
        self.marker, self.parent = marker, parent

    def score_episode(self, tree, faults, stream):
        if os.getpid() != self.parent and not Path(self.marker).exists():
            Path(self.marker).touch()
            os._exit(9)
        return super().score_episode(tree, faults, stream)
"""


def test_a_helper_that_dies_holding_two_pieces_has_both_scored_again(tmp_path: Path) -> None:
    (tmp_path / "dying_task.py").write_text(textwrap.dedent(DYING_ONCE))
    sys.path.insert(0, str(tmp_path))
    try:
        from dying_task import DiesOnce  # type: ignore[import-not-found]

        from evobt.evaluate.jobs import ScoringJob
        from evobt.evaluate.local_pool import LocalPool
        from evobt.evaluate.scoring import make_task_scorer
        from evobt.tasks.bricks import SOLVED_TREE

        task = DiesOnce(str(tmp_path / "died"), os.getpid())
        pool = LocalPool(ScoringJob.of(task, "dying_task:DiesOnce", "auto"), 2)
        home = make_task_scorer(task, "noisy", 4)
        trees = [("pick_blue",), ("pick_red",), tuple(SOLVED_TREE.split())]
        pieces = [([tree] * 20, list(range(20 * k, 20 * k + 20))) for k, tree in enumerate(trees * 3)]
        try:
            results = pool.score(("noisy", 4), pieces, home)
        finally:
            pool.close()
        assert (tmp_path / "died").exists() and pool.restarts == 1
        assert results == [tuple(map(list, home(*piece))) for piece in pieces]
        assert 0 < pool.pieces_at_home < len(pieces)
    finally:
        sys.path.remove(str(tmp_path))


def test_pieces_and_results_larger_than_a_pipe_holds_do_not_block_each_other() -> None:
    """The run sends a helper its next piece while the helper sends the results of the
    one before: with both larger than a pipe's buffer, neither may wait on the other."""
    import threading

    from evobt.evaluate.jobs import ScoringJob
    from evobt.evaluate.local_pool import LocalPool
    from evobt.evaluate.scoring import make_task_scorer
    from evobt.tasks.pickplace.task import PickPlaceTask

    task = PickPlaceTask(1)
    pool = LocalPool(ScoringJob.of(task, "pickplace", "auto"), 2)
    tree = ("s(", "localise", "up", ")")
    size = 60_000  # about 0.5 MB of results a piece, more than the pipe's buffer
    pieces = [([tree] * size, list(range(k * size, (k + 1) * size))) for k in range(4)]
    scored: list = []
    worker = threading.Thread(target=lambda: scored.append(pool.score(("stoch3", 2), pieces)), daemon=True)
    try:
        worker.start()
        worker.join(timeout=120)
        assert scored, "the run and its helper waited on each other"
    finally:
        if not worker.is_alive():
            pool.close()
    home = make_task_scorer(task, "stoch3", 2)
    assert scored[0] == [tuple(map(list, home(*piece))) for piece in pieces]
