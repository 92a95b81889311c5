"""Learning runs: the run folder, reproducibility, resume after SIGKILL and Ctrl-C, bad input."""

from __future__ import annotations

import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from evobt.gp.config import make_config
from evobt.gp.search import SearchState
from evobt.learn import learn, resume
from evobt.learn.session import LearningSession, RunFolder
from support import comparable, log_without_wall

SEARCHES = {
    "paper": {"preset": "paper", "faults": "stoch3", "generations": 300, "seed": 3, "final_episodes": 50},
    "racing": {
        "preset": "racing", "faults": "stoch3", "generations": 100, "seed": 3, "final_episodes": 50, "islands": 2,
        "restart_after": 30, "select_episodes": 100, "confirm_episodes": 100,
    },
    "default": {
        "preset": "default", "faults": "stoch3", "generations": 40, "seed": 3, "final_episodes": 50,
        "race_max": 100, "stop_min_generations": 12, "tidy_episodes": 300,
        "islands": 2, "restart_after": 30, "select_episodes": 100, "confirm_episodes": 100, "polish_screen": 20,
        "polish_check": 200,
    },
}
RUN_FILES = {
    "config.toml", "meta.json", "log.csv", "history.tsv", "best.json", "curve.png", "tree.png", "final.json",
    "checkpoint",
}


def evobt(*args: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "evobt", *args], capture_output=True, text=True, timeout=timeout, check=False
    )


@pytest.fixture(scope="module", params=sorted(SEARCHES))
def small(request: pytest.FixtureRequest) -> dict[str, object]:
    """A short run of each search: everything below holds for each."""
    return SEARCHES[request.param]


class Stop(Exception):
    """Ends a run between checkpoints, as a kill would: nothing after the last one is kept."""


def stopped_run(values: dict[str, object], folder: Path, generation: int, every: int = 10) -> None:
    """Start a run in ``folder`` and stop it at ``generation``, checkpoints every ``every`` generations."""

    def stop(state: SearchState) -> None:
        if state.generation == generation:
            raise Stop

    session = LearningSession(make_config(values), RunFolder(folder), quiet=True, checkpoint_generations=every,
                              on_generation=stop)
    with pytest.raises(Stop):
        session.run(session.start_new())


@pytest.fixture(scope="module")
def reference_run(tmp_path_factory: pytest.TempPathFactory, small: dict[str, object]) -> Path:
    folder = tmp_path_factory.mktemp("runs") / "uninterrupted"
    learn(make_config(small), folder, quiet=True)
    return folder


def small_toml(small: dict[str, object]) -> str:
    return "".join(f"{key} = {value!r}\n".replace("'", '"') for key, value in small.items())


def test_a_run_folder_holds_every_result_file(reference_run: Path, small: dict[str, object]) -> None:
    assert {path.name for path in reference_run.iterdir()} == RUN_FILES
    header = (reference_run / "log.csv").read_text().splitlines()[0]
    assert header == "generation,episodes,best_fitness,mean_fitness,best_length,wall_s"
    rows = log_without_wall(reference_run)[1:]
    settled = json.loads((reference_run / "meta.json").read_text())["stop_reason"] == "best tree settled"
    assert [int(row[0]) for row in rows] == list(range(len(rows) if settled else small["generations"]))
    episodes = [int(row[1]) for row in rows]
    config = make_config(small)
    shared = len(config.initial_trees)  # every island starts from them; they are scored once
    first = (config.population if config.search == "paper-gp"
             else (config.islands * (config.population - shared) + shared) * config.race_start)
    assert episodes == sorted(episodes) and episodes[0] == first
    best = json.loads((reference_run / "best.json").read_text())
    assert best["text"] == " ".join(best["tokens"])
    if config.search == "paper-gp":
        assert best["fitness"] == pytest.approx(float(rows[-1][2]))
    else:
        low, high = best["fitness_ci95"]
        assert best["evaluations"] == config.confirm_episodes and low <= best["fitness"] <= high
    final = json.loads((reference_run / "final.json").read_text())
    low, high = final["success_ci95"]
    assert final["episodes"] == 50 and low <= final["success_rate"] <= high
    meta = json.loads((reference_run / "meta.json").read_text())
    assert meta["status"] == "finished" and meta["seed"] == 3
    config = make_config(__import__("tomllib").loads((reference_run / "config.toml").read_text()))
    assert config == make_config(small)


def test_same_configuration_and_seed_give_the_same_folder(
    reference_run: Path, small: dict[str, object], tmp_path: Path
) -> None:
    learn(make_config(small), tmp_path / "again", quiet=True)
    assert comparable(tmp_path / "again") == comparable(reference_run)


def test_another_seed_gives_another_run(reference_run: Path, small: dict[str, object], tmp_path: Path) -> None:
    learn(make_config({**small, "seed": 4}), tmp_path / "other", quiet=True)
    assert log_without_wall(tmp_path / "other") != log_without_wall(reference_run)


def test_sigkill_at_three_random_moments_then_resume_matches(
    reference_run: Path, small: dict[str, object], tmp_path: Path
) -> None:
    """The killed runs use the readable engine (slow enough to be caught mid-run); the
    uninterrupted one the default engine: the folders must still be equal."""
    folder = tmp_path / "killed"
    config_file = tmp_path / "small.toml"
    config_file.write_text(small_toml(small))
    start = ["--config", str(config_file), "--out", str(folder)]
    again = ["--resume", str(folder)]
    common = ["--quiet", "--checkpoint-every", "7", "--engine", "reference"]
    rng = random.Random(42)
    for attempt in range(3):
        command = [sys.executable, "-m", "evobt", "learn", *(start if attempt == 0 else again), *common]
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while not (folder / "checkpoint" / "checkpoint.json").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(rng.uniform(0.0, 0.8))
        process.send_signal(signal.SIGKILL)
        process.wait()
    result = evobt("learn", *again, *common)
    assert result.returncode == 0, result.stderr
    assert comparable(folder) == comparable(reference_run)


def test_ctrl_c_writes_a_checkpoint_and_outputs_then_resume_finishes(
    reference_run: Path, small: dict[str, object], tmp_path: Path
) -> None:
    folder = tmp_path / "interrupted"
    config_file = tmp_path / "small.toml"
    config_file.write_text(small_toml(small))
    process = subprocess.Popen(
        [sys.executable, "-m", "evobt", "learn", "--config", str(config_file), "--out", str(folder), "--quiet",
         "--engine", "reference"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while not (folder / "checkpoint" / "checkpoint.json").exists() and time.monotonic() < deadline:
        time.sleep(0.02)
    process.send_signal(signal.SIGINT)
    _, stderr = process.communicate(timeout=60)
    if process.returncode == 0:
        pytest.skip("the run finished before the interrupt arrived")
    assert process.returncode == 130
    assert "Traceback" not in stderr
    assert {"best.json", "curve.png", "tree.png", "log.csv"} <= {p.name for p in folder.iterdir()}
    assert json.loads((folder / "meta.json").read_text())["status"] == "interrupted"
    result = evobt("learn", "--resume", str(folder), "--quiet")
    assert result.returncode == 0, result.stderr
    assert comparable(folder) == comparable(reference_run)


def test_resuming_says_which_checkpoint_and_survives_a_corrupt_newest(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    result = evobt("learn", "--faults", "deterministic", "--generations", "60", "--out", str(folder), "--quiet",
                   "--checkpoint-every", "10")
    assert result.returncode == 0, result.stderr
    meta = json.loads((folder / "meta.json").read_text())
    meta["status"] = "interrupted"
    (folder / "meta.json").write_text(json.dumps(meta))
    snapshot = folder / "checkpoint" / "checkpoint.json"
    previous = folder / "checkpoint" / "checkpoint.prev.json"
    previous.write_bytes(snapshot.read_bytes())
    snapshot.write_bytes(snapshot.read_bytes()[:-40])
    result = evobt("learn", "--resume", str(folder))
    assert result.returncode == 0, result.stderr
    assert "checkpoint.prev.json" in result.stderr
    assert len((folder / "log.csv").read_text().splitlines()) == 61


def test_resume_of_a_folder_that_is_not_a_run(tmp_path: Path) -> None:
    result = evobt("learn", "--resume", str(tmp_path))
    assert result.returncode == 2
    assert result.stderr.startswith("error:") and len(result.stderr.strip().splitlines()) == 1


def test_resume_with_every_checkpoint_corrupt_leaves_the_folder_untouched(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    result = evobt("learn", "--faults", "deterministic", "--generations", "30", "--out", str(folder), "--quiet")
    assert result.returncode == 0
    meta = json.loads((folder / "meta.json").read_text())
    meta["status"] = "interrupted"
    (folder / "meta.json").write_text(json.dumps(meta))
    (folder / "checkpoint" / "checkpoint.json").write_text("{not json")
    before = {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()}
    result = evobt("learn", "--resume", str(folder))
    assert result.returncode == 2
    assert "no usable checkpoint" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert {p: p.read_bytes() for p in folder.rglob("*") if p.is_file()} == before


QUICK = {"generations": 150, "seed": 1, "final_episodes": 20}
CACHE_CASES = {
    # keys only: the paper's GP never scores a genome again once it has left
    "paper": {**QUICK, "preset": "paper", "faults": "stoch3"},
    # whole entries of every genome: offspring may be genomes scored before
    "paper-revisiting": {**QUICK, "preset": "paper", "faults": "stoch3", "fresh_offspring": False},
    # whole entries of trees of the initial length: restarts that find no new random tree reuse old ones
    "racing-restarts": {**QUICK, "faults": "stoch3", "initial_length": 2, "restart_after": 10,
                        "select_episodes": 50, "confirm_episodes": 50},
    # the reference tree of paired races, changed by the hall's leader, is saved and read back
    "racing-paired": {**QUICK, "faults": "stoch3", "race_paired": True, "race_max": 40,
                      "select_episodes": 50, "confirm_episodes": 50},
}


@pytest.mark.parametrize("values", CACHE_CASES.values(), ids=CACHE_CASES.keys())
def test_a_run_stopped_between_checkpoints_resumes_exactly(tmp_path: Path, values: dict[str, object]) -> None:
    learn(make_config(values), tmp_path / "whole", quiet=True)
    stopped_run(values, tmp_path / "stopped", 95, every=7)
    assert (tmp_path / "stopped" / "checkpoint" / "genomes.bin").exists()
    resume(tmp_path / "stopped", quiet=True)
    assert comparable(tmp_path / "stopped") == comparable(tmp_path / "whole")
    assert comparable(tmp_path / "whole")["checkpoints"] == ["checkpoint.json"]


def folder_bytes(folder: Path) -> int:
    return sum(path.stat().st_size for path in folder.rglob("*") if path.is_file())


def test_run_folders_stay_small(tmp_path: Path) -> None:
    """The goal: at most 5 MB for an 8000-generation run folder. The genome file grows with
    the generations, so a quarter of the run must take under a quarter of that, with
    authors-code stoch3 (the most genomes a generation of the paper's GP scores); a
    finished folder keeps its last snapshot only."""
    values = {"preset": "authors-code", "faults": "stoch3", "generations": 2000, "seed": 1, "final_episodes": 20}
    folder = tmp_path / "run"
    stopped_run(values, folder, 1999, every=100)
    assert folder_bytes(folder) < 5_000_000 / 4
    resume(folder, quiet=True)
    assert [path.name for path in (folder / "checkpoint").iterdir()] == ["checkpoint.json"]
    assert (folder / "checkpoint" / "checkpoint.json").stat().st_size < 50_000


def test_a_damaged_newest_block_of_the_genome_file_falls_back_to_the_previous_checkpoint(
    reference_run: Path, small: dict[str, object], tmp_path: Path
) -> None:
    folder = tmp_path / "run"
    generations = len(log_without_wall(reference_run)) - 1  # the default search may stop before its last
    every = generations // 5
    stopped_run(small, folder, 3 * every + 1, every=every)
    genomes = folder / "checkpoint" / "genomes.bin"
    data = bytearray(genomes.read_bytes())
    data[-1] ^= 0x01  # the block of the newest checkpoint (generation 3 * every)
    genomes.write_bytes(bytes(data))
    result = evobt("learn", "--resume", str(folder))
    assert result.returncode == 0, result.stderr
    assert f"from checkpoint/checkpoint.prev.json at generation {2 * every}" in result.stderr
    assert comparable(folder) == comparable(reference_run)


def test_a_folder_of_an_older_checkpoint_format_is_one_line_exit_2(tmp_path: Path) -> None:
    """A folder of evobt-checkpoint-2 (the fitness journal, journal.tsv) cannot be resumed."""
    folder = tmp_path / "run"
    stopped_run({**QUICK, "preset": "paper"}, folder, 50)
    checkpoints = folder / "checkpoint"
    body = json.loads((checkpoints / "checkpoint.json").read_text())["body"]
    for key in ("live", "tokens", "genomes"):
        body.pop(key)
    (checkpoints / "journal.tsv").write_text("0\t-786.0\tlocalise\n")
    body.update(format="evobt-checkpoint-2", journal_bytes=18, journal_sha256="0" * 64)
    checksum = hashlib.sha256(json.dumps(body, sort_keys=True).encode()).hexdigest()
    (checkpoints / "checkpoint.json").write_text(json.dumps({"sha256": checksum, "body": body}, sort_keys=True))
    (checkpoints / "genomes.bin").unlink()
    result = evobt("learn", "--resume", str(folder))
    assert result.returncode == 2
    assert result.stderr.startswith("error:") and len(result.stderr.strip().splitlines()) == 1
    assert "another evobt version" in result.stderr and "evobt-checkpoint-2" in result.stderr


@pytest.mark.parametrize(
    ("content", "expected"),
    [
        ("populaton = 30\n", "did you mean 'population'"),
        ("p_add = 1.7\n", "outside [0, 1]"),
        ("population = 3\n", "population must be at least 4"),
        ("crossover_fraction = 0.7\nmutation_fraction = 0.6\n", "crossover_fraction + mutation_fraction"),
        ('pool = "nowhere"\n', "unknown pool"),
        ('faults = "stoch9"\n', "unknown fault level"),
        ("p_add = 0.5\n", "p_change + p_add + p_delete"),
        ('generations = "many"\n', "generations must be a whole number"),
        ("[table]\nx = 1\n", "flat table"),
        ("generations = \n", "not valid TOML"),
    ],
)
def test_bad_configuration_is_one_line_exit_2_before_any_work(tmp_path: Path, content: str, expected: str) -> None:
    config_file = tmp_path / "bad.toml"
    config_file.write_text(content)
    out = tmp_path / "out"
    result = evobt("learn", "--config", str(config_file), "--out", str(out))
    assert result.returncode == 2
    assert expected in result.stderr and len(result.stderr.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize("flags", [["--population", "2"], ["--generations", "0"], ["--faults", "x"], ["--seed", "-1"]])
def test_bad_flags_are_one_line_exit_2(tmp_path: Path, flags: list[str]) -> None:
    result = evobt("learn", *flags, "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and len(result.stderr.strip().splitlines()) == 1


def test_an_existing_run_is_not_overwritten(reference_run: Path) -> None:
    result = evobt("learn", "--out", str(reference_run))
    assert result.returncode == 2 and "--resume" in result.stderr


@pytest.mark.skipif(os.geteuid() == 0, reason="root can write anywhere")
def test_an_unwritable_folder_is_reported_at_once(tmp_path: Path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    result = evobt("learn", "--generations", "5", "--out", str(locked / "run"))
    assert result.returncode == 2 and "cannot" in result.stderr


def test_a_file_in_place_of_the_folder_is_reported_at_once(tmp_path: Path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    result = evobt("learn", "--generations", "5", "--out", str(blocker / "run"))
    assert result.returncode == 2 and result.stderr.startswith("error: cannot create")


def test_resuming_a_finished_run_changes_nothing(reference_run: Path) -> None:
    before = {p: p.read_bytes() for p in reference_run.rglob("*") if p.is_file()}
    result = resume(reference_run, quiet=True)
    assert result.finished
    assert {p: p.read_bytes() for p in reference_run.rglob("*") if p.is_file()} == before


def test_a_time_limit_stops_evolving_and_is_recorded(tmp_path: Path) -> None:
    folder = tmp_path / "limited"
    result = evobt("learn", "--preset", "racing", "--faults", "stoch3", "--generations", "1000000",
                   "--episode-budget", "1000000000",
                   "--time-limit", "1.5s", "--out", str(folder), "--quiet", "--workers", "1")
    assert result.returncode == 0, result.stderr
    meta = json.loads((folder / "meta.json").read_text())
    assert meta["stop_reason"] == "time limit reached" and meta["time_limit_s"] == 1.5
    assert 'time_limit_s = 1.5' in (folder / "config.toml").read_text()
    rows = log_without_wall(folder)
    assert 1 < len(rows) < 1_000_000 and (folder / "final.json").exists()


@pytest.mark.parametrize(
    ("words", "message"),
    [
        (["--time-limit", "soon"], "'soon' is not a duration such as 90s, 15m, 2h or 1h30m"),
        (["--time-limit", "0s"], "'0s' must be a positive duration"),
        (["--workers", "-1"], "-1 is out of range (from 0 to 4096)"),
        (["--executor", "slurm"], "invalid choice: 'slurm'"),
    ],
)
def test_bad_worker_and_time_options_are_one_line(words: list[str], message: str, tmp_path: Path) -> None:
    result = evobt("learn", *words, "--out", str(tmp_path / "x"))
    assert result.returncode == 2 and message in result.stderr and len(result.stderr.splitlines()) == 1


def test_durations_read_as_people_write_them() -> None:
    from evobt.cli.options import duration

    assert [duration(text) for text in ("90", "90s", "15m", "2h", "1h30m", "0.5h", "1d")] == [
        90.0, 90.0, 900.0, 7200.0, 5400.0, 1800.0, 86400.0,
    ]


@pytest.mark.parametrize(
    ("values", "message"),
    [
        ({"workers": 5000}, "workers must be from 0 (one per core) to 4096"),
        ({"executor": "slurm"}, "unknown executor 'slurm'; known: local, ray"),
        ({"ray_address": "host:1"}, "ray_address is for the ray executor"),
        ({"time_limit_s": -1}, "time_limit_s must be 0 (no limit) or positive"),
    ],
)
def test_bad_execution_values_are_refused(values: dict[str, object], message: str) -> None:
    from evobt.errors import EvobtError

    with pytest.raises(EvobtError, match=__import__("re").escape(message)):
        make_config({"faults": "deterministic", **values})


def test_a_run_that_forgets_the_genomes_that_left_its_search_is_the_same_run(
    reference_run: Path, small: dict[str, object], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the cache cut to its live genomes every generation, the run does not change: the
    search refuses forgotten genomes as before and never reads anything else of them."""
    import evobt.learn.session as session

    monkeypatch.setattr(session, "ENTRIES_KEPT", 100)
    forgotten: list[int] = []
    original = session.FitnessCache.forget

    def counting(self: session.FitnessCache, keep: object) -> int:
        gone = original(self, keep)  # type: ignore[arg-type]
        forgotten.append(gone)
        return gone

    monkeypatch.setattr(session.FitnessCache, "forget", counting)
    learn(make_config(small), tmp_path / "forgetful", quiet=True)
    assert comparable(tmp_path / "forgetful") == comparable(reference_run)
    if small["preset"] != "paper":  # the paper's GP with fresh offspring forgets all but its population
        assert sum(forgotten) > 1000
    assert forgotten
