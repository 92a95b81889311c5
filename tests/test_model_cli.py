"""``evobt model fit``, ``evobt model check`` and ``evobt learn --via-model``, end to end on
the state machine as the detailed task (cheap), and one MuJoCo episode recorded."""

from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

import pytest

from evobt.cli import main
from evobt.engine.status import Status
from evobt.fitting.explore import schedule
from evobt.fitting.loop import ViaModelConfig, via_model
from evobt.fitting.play import DetailedTask, record_episodes
from evobt.genome.forms import tokens_from_text
from evobt.rng import RandomStream
from evobt.tasks.fitted.model import load_model
from evobt.tasks.pickplace.abstract import FEATURES

PLAN = tokens_from_text(
    "f( task_done? s( f( have_block? s( localise tuck up move_pick0 down pick ) ) up move_place down place ) )"
)


def test_model_fit_writes_a_model_that_learn_reads(tmp_path: Path, capsys) -> None:
    out = tmp_path / "m.json"
    assert main(["model", "fit", "--task", "pickplace", "--faults", "stoch3", "--episodes", "60", "--workers", "1",
                 "--out", str(out)]) == 0
    line = capsys.readouterr().err
    assert "fitted 60 detailed episodes of 'pickplace' at 'stoch3'" in line and str(out) in line
    model = load_model(out)
    assert model.source["episodes"] == 60 and model.source["faults"] == "stoch3"
    assert main(["evaluate", " ".join(PLAN), "--task", f"model:{out}", "--faults", "stoch3", "--episodes", "50",
                 "--json"]) == 0
    scored = json.loads(capsys.readouterr().out)
    assert scored["completed_fraction"] > 0.7


def test_the_episodes_of_a_fit_are_the_same_on_two_workers(tmp_path: Path) -> None:
    detailed = DetailedTask("pickplace")
    jobs = schedule([PLAN], detailed.load().pools["scenario1"].leaves, 8)
    one = record_episodes(detailed, "stoch3", jobs, 11, workers=1)
    two = record_episodes(detailed, "stoch3", jobs, 11, workers=2)
    assert [log.as_data() for log in one] == [log.as_data() for log in two]
    assert [tree for tree, _ in jobs[::4]] == [PLAN] * 2  # every fourth episode plays the guiding tree
    for probe, _ in jobs[2::4]:  # probes: one action inserted before some of the leaves
        extra = [token for token in probe if token not in PLAN or probe.count(token) > PLAN.count(token)]
        assert len(probe) > len(PLAN) and len(set(extra)) == 1


def test_model_check_prints_the_rank_correlation_and_each_named_tree(tmp_path: Path, capsys) -> None:
    out = tmp_path / "m.json"
    main(["model", "fit", "--task", "pickplace", "--faults", "stoch3", "--episodes", "80", "--workers", "1",
          "--out", str(out)])
    capsys.readouterr()
    assert main(["model", "check", str(out), "--task", "pickplace", "--faults", "stoch3", "--random-trees", "30",
                 "--episodes", "3", "--workers", "1", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["trees"] == 32 and report["hand_written"] is None  # the state machine has no other model
    assert -1.0 <= report["fitted"]["rank_correlation"] <= 1.0
    assert 0.0 <= report["fallback_share"] <= 1.0
    assert [row["named"] for row in report["per_tree"][:3]] == [True, True, False]


@pytest.mark.parametrize(
    ("argv", "problem"),
    [
        (["model", "check", "MISSING.json", "--task", "pickplace"], "cannot read model"),
        (["model", "fit", "--task", "bricks", "--episodes", "3", "--out", "x.json"], "cannot be fitted"),
        (["model", "fit", "--task", "pickplace", "--faults", "stoch9", "--episodes", "3", "--out", "x.json"],
         "unknown fault level 'stoch9'"),
        (["learn", "--task", "model:MISSING.json"], "cannot read model"),
        (["learn", "--model-budget", "300"], "--model-budget and --model-target go with --via-model"),
        (["learn", "--via-model", "--model-target", "1.7"], "1.7 is not from 0 to 1"),
        (["learn", "--via-model", "--task", "pickplace", "--confirm", "mujoco"], "no --config, --init or --confirm"),
        (["learn", "--via-model", "--task", "bricks"], "cannot be fitted"),
    ],
)
def test_model_commands_refuse_bad_input_in_one_line(argv, problem, tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)
    done = subprocess.run([sys.executable, "-m", "evobt", *argv], capture_output=True, text=True)
    assert done.returncode == 2
    assert problem in done.stderr and done.stderr.count("\n") == 1 and "Traceback" not in done.stderr


def test_via_model_learns_confirms_records_its_rounds_and_resumes(tmp_path: Path) -> None:
    out = tmp_path / "vm"
    config = ViaModelConfig("pickplace", {}, "stoch3", 1, workers=1, first_episodes=60, confirm_episodes=20,
                            budget=120, learn_values={"episode_budget": 30_000})
    result = via_model(config, out, quiet=True)
    state = json.loads((out / "via_model.json").read_text())
    assert state["status"] == "finished" and len(state["rounds"]) == len(result.rounds) >= 1
    probed = sum(not r.holds for r in result.rounds)  # a round that does not hold probes its tree too
    assert result.detailed_episodes == min(120, 60 + 20 * len(result.rounds) + 20 * probed)
    assert len((out / "episodes.jsonl").read_text().splitlines()) == result.detailed_episodes
    assert (out / "round-1" / "model.json").exists() and (out / "round-1" / "run" / "final.json").exists()
    assert (out / "rounds.tsv").read_text().count("\n") == 1 + len(result.rounds)
    assert "fallback_share" in (out / "rounds.tsv").read_text().splitlines()[0]
    assert all(0.0 <= r.fallback_share <= 1.0 for r in result.rounds)
    best = json.loads((out / "best.json").read_text())
    assert best["text"] == result.tree and best["holds"] == result.holds
    if result.holds:
        assert result.detailed_success >= config.target
    assert via_model(config, out, quiet=True).tree == result.tree  # finished: read back, nothing played
    with pytest.raises(Exception, match="another configuration"):
        via_model(ViaModelConfig("pickplace", {}, "stoch3", 2, first_episodes=60, budget=120), out, quiet=True)


def test_via_model_continues_after_a_kill_with_its_recorded_episodes(tmp_path: Path) -> None:
    out = tmp_path / "vm"
    config = ViaModelConfig("pickplace", {}, "deterministic", 3, workers=1, first_episodes=40, confirm_episodes=10,
                            budget=60, learn_values={"episode_budget": 20_000})
    whole = via_model(config, tmp_path / "whole", quiet=True)
    out.mkdir()
    lines = (tmp_path / "whole" / "episodes.jsonl").read_text().splitlines(keepends=True)
    (out / "episodes.jsonl").write_text("".join(lines[:25]) + lines[25][:40])  # killed while writing episode 26
    (out / "via_model.json").write_text(json.dumps({"status": "running", "config": json.loads(json.dumps(
        config.__dict__)), "detailed_episodes": 25, "wall_s": 1.0, "rounds": []}))
    again = via_model(config, out, quiet=True)
    assert again.tree == whole.tree and again.detailed_episodes == whole.detailed_episodes
    assert (out / "episodes.jsonl").read_text() == (tmp_path / "whole" / "episodes.jsonl").read_text()


def test_a_mujoco_episode_is_recorded_with_the_physics_outcome_of_each_step() -> None:
    pytest.importorskip("mujoco")
    detailed = DetailedTask("mujoco")
    log = detailed.load().record_episode(PLAN, "deterministic", RandomStream.for_episode(1, 0))
    part = log.parts[0]
    feature = {name: index for index, name in enumerate(FEATURES)}
    finished = [(s.action, s.result) for s in part.steps if s.result != Status.RUNNING]
    assert ("pick", Status.SUCCESS) in finished and ("move_place", Status.SUCCESS) in finished
    assert log.completed and part.end is not None and part.end.state[feature["task_done?"]] == 1
    placing = [s for s in part.steps if s.action == "place"]
    assert placing and placing[-1].after[feature["task_done?"]] == 1  # the place that ended the task is recorded


def test_learn_via_model_from_the_command_line_and_resume_of_its_folder(tmp_path: Path) -> None:
    out = tmp_path / "vm"
    command = [sys.executable, "-m", "evobt", "learn", "--via-model", "--task", "pickplace", "--faults",
               "deterministic", "--seed", "2", "--episode-budget", "20000", "--model-budget", "260", "--workers", "1",
               "--out", str(out)]
    first = subprocess.run(command, capture_output=True, text=True)
    assert first.returncode == 0, first.stderr
    assert "explored: 200 detailed episodes of 'pickplace' at 'deterministic'" in first.stderr
    assert "round 1: model of 200 detailed episodes" in first.stderr
    summary = first.stdout.splitlines()[0]
    assert "in 'pickplace'" in summary and f"run folder: {out}" in first.stdout
    again = subprocess.run([sys.executable, "-m", "evobt", "learn", "--resume", str(out)], capture_output=True,
                           text=True)
    assert again.returncode == 0 and again.stdout.splitlines()[0] == summary
    killed = tmp_path / "killed"  # stopped while it explored: the folder already names its run
    started = subprocess.Popen([*command[:-1], str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 60
    while not (killed / "episodes.jsonl").exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    started.kill()
    started.wait()
    assert json.loads((killed / "via_model.json").read_text())["status"] == "running"
    resumed = subprocess.run([sys.executable, "-m", "evobt", "learn", "--resume", str(killed)], capture_output=True,
                             text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert resumed.stdout.splitlines()[0].split(": success")[0] == summary.split(": success")[0]
    config = json.loads((out / "via_model.json").read_text())["config"]
    assert config["learn_values"] == {"episode_budget": 20000} and config["budget"] == 260
