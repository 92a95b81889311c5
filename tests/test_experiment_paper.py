"""``evobt experiment paper``: one folder for the four experiments, claims with verdicts, resume, refusals."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.experiments import experiment
from evobt.experiments.paper import PAPER_EXPERIMENTS, run_paper
from evobt.experiments.paper_report import Part, faults_claim, noise_claim, safety_claim, scenarios_claim
from evobt.experiments.report import RunData
from evobt.experiments.runner import ExperimentProgress
from evobt.experiments.runs import RunOutcome, RunSpec
from evobt.learn.lock import folder_lock

TINY = ["--runs", "1", "--generations", "20", "--final-episodes", "20"]
VERDICT = re.compile(r"\*\*(holds|holds in the mean only \(\d+/\d+ runs\)|holds in most runs \(\d+/\d+ runs\)"
                     r"|does not hold \(.+\))\*\*")


def evobt(*words: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "evobt", "experiment", "paper", *words],
                          capture_output=True, text=True, check=False, timeout=120)


@pytest.fixture(scope="module")
def paper(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("paper") / "paper"
    result = run_paper(folder, runs=1, generations=20, final_episodes=20, jobs=2, quiet=True)
    assert not result.failures and len(result.outcomes) == 13
    return folder


def test_the_four_experiments_share_one_folder(paper: Path) -> None:
    assert json.loads((paper / "experiment.json").read_text())["experiment"] == "paper"
    for name in PAPER_EXPERIMENTS:
        for file in ("experiment.json", "summary.md", "curves.png", "curves.csv"):
            assert (paper / name / file).exists(), (name, file)
        assert json.loads((paper / name / "experiment.json").read_text())["experiment"] == name
        for condition in experiment(name).conditions:
            assert (paper / name / condition.name / "run-1" / "final.json").exists()
            assert 'search = "paper-gp"' in (paper / name / condition.name / "run-1" / "config.toml").read_text()


def test_the_report_gives_every_claim_a_verdict_and_every_figure(paper: Path) -> None:
    report = (paper / "report.md").read_text()
    table = report.split("| claim | what evobt measured | verdict |\n|---|---|---|\n")[1].split("\n\n")[0]
    claims = table.splitlines()
    assert len(claims) == 3 and all(VERDICT.search(line) for line in claims)
    beyond = report.split("## Beyond the paper: scenarios 2 and 3")[1].split("## Figures and tables")[0]
    assert "come from the authors' code, not from a claim of the paper" in beyond
    assert "| Does the paper's GP learn scenario 2 and scenario 3 as well? |" in beyond
    assert "The GP learns" not in report
    assert report.count("Verdict: **") == 4 and report.count("Rule: ") == 4
    for link in re.findall(r"\]\(([^)]+)\)", report):
        assert (paper / link).exists(), link
    for name in PAPER_EXPERIMENTS:
        assert f"({name}/curves.png)" in report
    assert "/tree.png)" in report  # figure 9


def test_running_again_redoes_no_run_and_the_same_report(paper: Path) -> None:
    stamps = {path: path.stat().st_mtime_ns for path in paper.glob("*/*/run-*/final.json")}
    report = (paper / "report.md").read_text()
    result = evobt(*TINY, "--quiet", "--out", str(paper))
    assert result.returncode == 0, result.stderr
    assert {path: path.stat().st_mtime_ns for path in paper.glob("*/*/run-*/final.json")} == stamps
    assert len(stamps) == 13 and (paper / "report.md").read_text() == report


def test_other_settings_are_refused(paper: Path) -> None:
    result = evobt("--runs", "1", "--generations", "30", "--final-episodes", "20", "--out", str(paper))
    assert result.returncode == 2 and len(result.stderr.splitlines()) == 1
    assert result.stderr.startswith("error:") and "other settings (generations 20 -> 30)" in result.stderr


@pytest.mark.parametrize(
    "words", [["--preset", "racing"], ["--task", "bricks"], ["--runs", "0"], ["--executor", "slurm"], ["--bogus"],
              ["--ray-address", "127.0.0.1:1"]],
)
def test_bad_flags_are_one_line_exit_2(tmp_path: Path, words: list[str]) -> None:
    result = evobt(*words, "--out", str(tmp_path / "out"))
    assert result.returncode == 2 and result.stderr.startswith("error:")
    assert len(result.stderr.splitlines()) == 1 and not (tmp_path / "out").exists()


def test_a_sub_experiment_in_use_is_refused(tmp_path: Path) -> None:
    with folder_lock(tmp_path / "paper" / "safety"), pytest.raises(EvobtError, match="safety is in use by pid"):
        run_paper(tmp_path / "paper", runs=1, generations=20, quiet=True)


def _run(condition: str, index: int, *, success: float, best: float = -15.0, text: str = "localise",
         reached_at: int | None = 100) -> RunData:
    """A made-up finished run: its best fitness is -1000 until ``reached_at`` episodes, then ``best``."""
    episodes, curve = [50], [-1000.0]
    if reached_at is not None:
        episodes.append(reached_at)
        curve.append(best)
    return RunData(condition, index, episodes, curve, text, 1, success, 20)


def test_the_fault_claim_holds_in_the_mean_only_when_a_run_fails() -> None:
    faults = experiment("faults")
    runs = {c.name: [_run(c.name, 1, success=1.0), _run(c.name, 2, success=0.9)] for c in faults.conditions}
    assert faults_claim(Part(faults, runs), -15.0).verdict == "holds"
    runs["stoch4"][1] = _run("stoch4", 2, success=0.2, best=-650.0)
    assert faults_claim(Part(faults, runs), -15.0).verdict == "holds in the mean only (9/10 runs)"
    runs["stoch4"][0] = _run("stoch4", 1, success=0.6)
    assert faults_claim(Part(faults, runs), -15.0).verdict.startswith("does not hold (mean success rate 0.5 or less")
    del runs["stoch1"]
    assert faults_claim(Part(faults, runs), -15.0).verdict == "not measured (no finished run: stoch1)"


def test_the_noise_claim_needs_slower_pools_that_still_reach_the_threshold() -> None:
    noise = experiment("noise")
    necessary, low, high = (c.name for c in noise.conditions)
    runs = {necessary: [_run(necessary, k, success=1.0, reached_at=100) for k in (1, 2)],
            low: [_run(low, k, success=1.0, reached_at=300) for k in (1, 2)],
            high: [_run(high, 1, success=1.0, reached_at=500), _run(high, 2, success=1.0, reached_at=900)]}
    assert noise_claim(Part(noise, runs)).verdict == "holds"
    runs[high].append(_run(high, 3, success=0.0, reached_at=None))
    assert noise_claim(Part(noise, runs)).verdict == "holds in most runs (4/5 runs)"
    runs[low] = [_run(low, k, success=1.0, reached_at=50) for k in (1, 2)]
    assert noise_claim(Part(noise, runs)).verdict == "does not hold (not slowed: +7 non-essential behaviors)"


def test_the_safety_and_scenario_claims_count_runs() -> None:
    safety = experiment("safety")
    safe, risky = "move_place_s place", "move_place place"
    runs = {"delta0": [_run("delta0", k, success=1.0, text=risky) for k in (1, 2, 3)],
            "delta150": [_run("delta150", 1, success=1.0, text=safe), _run("delta150", 2, success=1.0, text=safe),
                         _run("delta150", 3, success=1.0, text=risky)]}
    assert safety_claim(Part(safety, runs)).verdict == "holds in most runs (5/6 runs)"
    scenarios = experiment("scenarios")
    runs = {f"scenario{k}": [_run(f"scenario{k}", 1, success=1.0), _run(f"scenario{k}", 2, success=0.0)]
            for k in (1, 2, 3)}
    assert scenarios_claim(Part(scenarios, runs)).verdict == "does not hold (2/4 runs complete the task)"


def test_time_left_comes_from_finished_runs_of_the_same_condition(tmp_path: Path) -> None:
    specs = [RunSpec(condition, k, {}, str(tmp_path / condition / f"run-{k}")) for condition in ("a", "b")
             for k in (1, 2, 3)]
    for spec, wall_s in ((specs[0], 10.0), (specs[3], 30.0)):
        Path(spec.folder).mkdir(parents=True)
        (Path(spec.folder) / "meta.json").write_text(json.dumps({"status": "finished", "wall_s": wall_s}))
    progress = ExperimentProgress("test", specs, enabled=False)
    assert progress.time_left() is None
    for spec in (specs[0], specs[3]):
        progress.finished(RunOutcome(spec.condition, spec.index, spec.folder))
    assert progress.time_left() == pytest.approx(2 * 10.0 + 2 * 30.0)  # no run running: one at a time
