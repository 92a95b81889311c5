"""Experiments: same results whatever the executor and job count, resume, failures reported."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.experiments import experiment, run_experiment
from evobt.experiments.definitions import EXPERIMENTS, run_seed

TINY = {"runs": 2, "generations": 25, "final_episodes": 20, "quiet": True}


def results(folder: Path) -> dict[str, str]:
    """The report files and every run's results, wall times aside."""
    found = {name: (folder / name).read_text() for name in ("curves.csv", "summary.md")}
    for best in sorted(folder.glob("*/run-*/best.json")):
        found[str(best.relative_to(folder))] = best.read_text()
        final = best.with_name("final.json")
        found[str(final.relative_to(folder))] = final.read_text()
    return found


@pytest.fixture(scope="module")
def one_job(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("exp") / "jobs1"
    result = run_experiment(experiment("safety"), folder, jobs=1, **TINY)
    assert not result.failures
    return folder


def test_an_experiment_writes_runs_curves_figure_and_summary(one_job: Path) -> None:
    for condition in ("delta0", "delta150"):
        for index in (1, 2):
            assert (one_job / condition / f"run-{index}" / "final.json").exists()
    assert (one_job / "curves.png").stat().st_size > 1000 and (one_job / "curves.svg").exists()
    rows = (one_job / "curves.csv").read_text().splitlines()
    assert rows[0] == "condition,run,episodes,best_fitness" and len(rows) == 1 + 4 * 25
    summary = (one_job / "summary.md").read_text()
    assert "delta 150" in summary and "use safe moves" in summary


def test_two_jobs_give_the_same_results(one_job: Path, tmp_path: Path) -> None:
    run_experiment(experiment("safety"), tmp_path / "jobs2", jobs=2, **TINY)
    assert results(tmp_path / "jobs2") == results(one_job)


@pytest.mark.xdist_group("ray")  # `ray stop` ends every Ray process of this machine
def test_ray_gives_the_same_results(one_job: Path, tmp_path: Path) -> None:
    pytest.importorskip("ray")
    run_experiment(experiment("safety"), tmp_path / "ray", jobs=2, executor="ray", **TINY)
    assert results(tmp_path / "ray") == results(one_job)


def test_running_again_keeps_finished_runs(one_job: Path) -> None:
    stamps = {path: path.stat().st_mtime_ns for path in one_job.glob("*/run-*/final.json")}
    run_experiment(experiment("safety"), one_job, jobs=2, **TINY)
    assert {path: path.stat().st_mtime_ns for path in one_job.glob("*/run-*/final.json")} == stamps


def test_other_settings_in_the_same_folder_are_refused(one_job: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "experiment", "safety", "--runs", "2", "--generations", "30",
         "--out", str(one_job)],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 2 and "other settings (generations 25 -> 30," in result.stderr


def test_more_runs_extend_a_folder_and_keep_its_runs(one_job: Path, tmp_path: Path) -> None:
    import shutil

    folder = tmp_path / "grown"
    shutil.copytree(one_job, folder)
    stamps = {path: path.stat().st_mtime_ns for path in folder.glob("*/run-*/final.json")}
    result = run_experiment(experiment("safety"), folder, jobs=2, **{**TINY, "runs": 3})
    assert not result.failures and json.loads((folder / "experiment.json").read_text())["runs"] == 3
    assert {path: path.stat().st_mtime_ns for path in stamps} == stamps
    assert sorted(path.parent.name for path in folder.glob("delta0/run-*/final.json")) == ["run-1", "run-2", "run-3"]
    # the runs it had are the first of the larger experiment: a new folder of three makes the same
    fresh = run_experiment(experiment("safety"), tmp_path / "three", jobs=2, **{**TINY, "runs": 3})
    assert not fresh.failures
    for run in ("run-1", "run-3"):
        assert (folder / "delta0" / run / "best.json").read_text() == (tmp_path / "three" / "delta0" / run /
                                                                         "best.json").read_text()
    with pytest.raises(EvobtError, match=r"other settings \(runs 3 -> 2\)"):
        run_experiment(experiment("safety"), folder, **TINY)


def test_a_failing_run_is_reported_and_the_others_finish(tmp_path: Path) -> None:
    folder = tmp_path / "exp"
    (folder / "delta0").mkdir(parents=True)
    (folder / "delta0" / "run-1").write_text("a file where a run folder should be")
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "experiment", "safety", "--runs", "2", "--generations", "10",
         "--final-episodes", "10", "--jobs", "2", "--quiet", "--out", str(folder)],
        capture_output=True, text=True, check=False,
    )
    assert result.returncode == 1
    assert "delta0/run-1 failed" in result.stderr and "Traceback" not in result.stderr
    assert (folder / "delta150" / "run-2" / "final.json").exists()
    assert (folder / "summary.md").exists()


def test_run_seeds_depend_on_condition_and_index_only() -> None:
    """Comparisons run every method on seeds 1 to N instead, so the same condition of two
    comparisons (racing-s1-stoch3 of search and of planning) is the same run."""
    drawn = [e for e in EXPERIMENTS.values() if not e.compares_searches]
    seeds = {run_seed(0, condition.name, index) for e in drawn for condition in e.conditions for index in range(1, 11)}
    assert len(seeds) == sum(len(e.conditions) for e in drawn) * 10
    assert run_seed(0, "stoch3", 1) != run_seed(1, "stoch3", 1)


def test_the_noise_experiment_counts_its_extra_behaviors() -> None:
    labels = [condition.label for condition in experiment("noise").conditions]
    assert labels == ["necessary behaviors", "+7 non-essential behaviors", "+21 non-essential behaviors"]


@pytest.mark.parametrize("address", ["127.0.0.1:1", "nonsense", "127.0.0.1:99999"])
def test_an_unreachable_or_malformed_ray_address_is_one_line_exit_2(tmp_path: Path, address: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "experiment", "safety", "--runs", "1", "--generations", "2",
         "--executor", "ray", "--ray-address", address, "--out", str(tmp_path / "exp")],
        capture_output=True, text=True, check=False, timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.startswith("error:") and len(result.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "exp").exists()


def test_an_experiment_runs_the_paper_gp_unless_given_a_preset(one_job: Path, tmp_path: Path) -> None:
    config = (one_job / "delta0" / "run-1" / "config.toml").read_text()
    assert 'search = "paper-gp"' in config and "generations = 25" in config
    run_experiment(experiment("safety"), tmp_path / "racing", jobs=2, preset="racing", **TINY)
    config = (tmp_path / "racing" / "delta0" / "run-1" / "config.toml").read_text()
    assert 'search = "racing"' in config
    assert '"preset": "racing"' in (tmp_path / "racing" / "experiment.json").read_text()
    run_experiment(experiment("safety"), tmp_path / "racing1", jobs=1, preset="racing", **TINY)
    assert results(tmp_path / "racing1") == results(tmp_path / "racing")


def test_the_search_experiment_compares_both_searches_on_the_same_seeds_and_episodes(tmp_path: Path) -> None:
    import csv
    import dataclasses

    folder = tmp_path / "search"
    search = experiment("search")
    assert search.comparison is not None
    lean = tuple(dataclasses.replace(method, overrides={**method.overrides, "tidy_episodes": 200})
                 if method.name == "default" else method for method in search.comparison.methods)
    comparison = dataclasses.replace(search.comparison, methods=lean, tidiness=50)
    search = dataclasses.replace(search, conditions=comparison.conditions(), comparison=comparison)
    result = run_experiment(search, folder, jobs=2, runs=1, generations=15, final_episodes=50, quiet=True)
    assert not result.failures
    with open(folder / "search.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    methods = {"paper", "racing", "plan-racing", "plan-racing-polish", "plan-racing-polish-branches", "default-0.1.0",
               "default"}
    assert len(rows) == 7 * len(methods) and {row["method"] for row in rows} == methods
    by_target: dict[str, list[dict[str, str]]] = {}
    for row in rows:
        by_target.setdefault(row["target"], []).append(row)
    for pair in by_target.values():
        assert {row["seed"] for row in pair} == {"1"}
        # the expert tree is scored on each run's own fresh episodes: the same seed gives the same episodes
        assert len({(row["expert_success"], row["expert_fitness"]) for row in pair}) == 1
    assert (folder / "search-episodes.png").stat().st_size > 1000 and (folder / "search-time.png").exists()
    summary = (folder / "summary.md").read_text()
    assert "matches expert" in summary and "scenario 3, stoch3" in summary
    assert "## Tidiness" in summary and "| default | 7 |" in summary


def test_the_planning_experiment_compares_gp_with_and_without_the_plan_where_the_planner_applies() -> None:
    names = [condition.name for condition in experiment("planning").conditions]
    targets = ("s1-stoch3", "s3-deterministic", "s3-stoch3", "bricks-noisy", "bricks-clutter-noisy",
               "bricks-clutter-hard", "microwave-noisy", "courier-noisy")
    assert names == [f"{method}-{target}" for target in targets for method in ("racing", "default")]


def test_a_planning_comparison_sets_the_planner_alone_beside_gp_with_and_without_its_tree(tmp_path: Path) -> None:
    import csv
    import dataclasses
    import tomllib

    from evobt.experiments.definitions import PLANNING, Target
    from evobt.plan import make_plan
    from evobt.tasks.pickplace.task import PickPlaceTask

    cheap = {"select_candidates": 4, "select_episodes": 50, "confirm_episodes": 50, "tidy_episodes": 200}
    s1 = next(target for target in PLANNING.targets if target.name == "s1-stoch3")
    bricks = next(target for target in PLANNING.targets if target.name == "bricks-clutter-noisy")
    targets = (Target(s1.name, s1.label, {**s1.settings, **cheap}, s1.expert),
               Target(bricks.name, bricks.label, {**bricks.settings, **cheap, "episode_budget": 3000}, bricks.expert))
    comparison = dataclasses.replace(PLANNING, targets=targets)
    small = dataclasses.replace(experiment("planning"), conditions=comparison.conditions(), comparison=comparison)
    folder = tmp_path / "planning"
    result = run_experiment(small, folder, jobs=2, runs=1, generations=10, final_episodes=50, quiet=True)
    assert not result.failures
    planned = make_plan(PickPlaceTask(1), faults="stoch3", alternatives=True, repair=True, seed=1).text
    started = tomllib.loads((folder / "default-s1-stoch3" / "run-1" / "config.toml").read_text())
    alone = tomllib.loads((folder / "racing-s1-stoch3" / "run-1" / "config.toml").read_text())
    assert started["initial_trees"] == [planned] and started["plan_repair"] and started["preset"] == "default"
    assert "initial_trees" not in alone
    with open(folder / "planning.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    methods = {(row["target"], row["method"]) for row in rows}
    assert methods == {(target.name, method) for target in targets for method in ("racing", "default", "planner")}
    planner = next(row for row in rows if row["method"] == "planner" and row["target"] == "s1-stoch3")
    assert planner["tree"] == planned and 0.5 < float(planner["success"]) <= 1.0
    summary = (folder / "summary.md").read_text()
    assert "planner alone" in summary and "at expert" in summary and "bricks-clutter, noisy" in summary
    assert (folder / "planning-episodes.png").exists() and (folder / "planning-time.png").exists()


def test_the_search_experiment_refuses_a_preset(tmp_path: Path) -> None:
    with pytest.raises(EvobtError, match="sets the preset of each condition"):
        run_experiment(experiment("search"), tmp_path / "x", preset="racing", **TINY)


def test_the_transfer_experiment_plays_every_best_tree_in_the_detailed_simulator_too(tmp_path: Path) -> None:
    """With a detailed simulator of the tests' own (test_confirm.Sweeping: two localise leaves never complete),
    the report says which best trees hold there, level by level, without and with confirmation."""
    import dataclasses

    from evobt.experiments.definitions import TRANSFER, Method, Target

    s1 = next(target for target in TRANSFER.targets if target.name == "s1-stoch3")
    cheap = {"select_candidates": 4, "select_episodes": 50, "confirm_episodes": 50, "tidy_episodes": 200,
             "polish_check": 200, "polish_screen": 20, "islands": 2}
    comparison = dataclasses.replace(
        TRANSFER, targets=(Target(s1.name, s1.label, {**s1.settings, **cheap}, s1.expert),),
        methods=(TRANSFER.methods[0],
                 Method("confirmed", "confirmed", {"preset": "default", "confirm_in": "test_confirm:Sweeping",
                                                   "confirm_in_episodes": 5})),
        detailed="test_confirm:Sweeping", detailed_episodes=5,
    )
    small = dataclasses.replace(experiment("transfer"), conditions=comparison.conditions(), comparison=comparison)
    folder = tmp_path / "transfer"
    result = run_experiment(small, folder, jobs=2, runs=1, generations=10, final_episodes=50, quiet=True)
    assert not result.failures
    summary = (folder / "summary.md").read_text()
    assert "## In test_confirm:Sweeping" in summary and "| scenario 1, stoch3 | confirmed | 1/1 | stoch3 |" in summary
    with open(folder / "transfer.csv", newline="") as handle:
        rows = {row["method"]: row for row in __import__("csv").DictReader(handle)}
    assert rows["confirmed"]["holds_in_detail"] == "True" and rows["confirmed"]["tree"].split().count("localise") <= 1


def test_methods_and_targets_choose_conditions_by_name_and_refuse_unknown_ones() -> None:
    from evobt.experiments.definitions import PLANNING, with_methods, with_targets

    chosen = with_targets(with_methods(PLANNING, ["default"]), ["microwave-noisy", "bricks-noisy"])
    assert [condition.name for condition in chosen.conditions()] == ["default-bricks-noisy", "default-microwave-noisy"]
    with pytest.raises(EvobtError, match="unknown target 'microwave'; this experiment's targets: s1-stoch3"):
        with_targets(PLANNING, ["microwave"])
    with pytest.raises(EvobtError, match="unknown method 'paper'"):
        with_methods(PLANNING, ["paper"])


@pytest.mark.parametrize(("flags", "fragment"), [
    (["safety", "--targets", "s1-stoch3"], "experiment 'safety' compares no methods; --targets is for"),
    (["planning", "--targets", "nowhere"], "unknown target 'nowhere'"),
])
def test_a_wrong_choice_of_targets_is_one_line_exit_2(tmp_path: Path, flags: list[str], fragment: str) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "experiment", *flags, "--out", str(tmp_path / "exp")],
        capture_output=True, text=True, check=False, timeout=60,
    )
    assert result.returncode == 2 and result.stderr.count("\n") == 1 and fragment in result.stderr
    assert not (tmp_path / "exp").exists()


def test_a_best_tree_s_detailed_results_are_kept_in_its_run_folder_and_replayed_only_when_they_differ(
    tmp_path: Path,
) -> None:
    from evobt.experiments.detailed import RECORD_NAME, DetailedPlayer
    from evobt.gp.config import make_config

    config = make_config({"faults": "stoch3"})
    text = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
    tree = tuple(text.split())
    record = tmp_path / RECORD_NAME
    player = DetailedPlayer("test_confirm:Sweeping", 4)
    try:
        played = player.check(config, tree, 7, 100, tmp_path)
        assert played.levels["deterministic"] == (1.0, 1.0, 4) and played.holds
        # the record is what a later report reads: marked, it comes back as written
        marked = json.loads(record.read_text())
        marked["levels"]["deterministic"]["detailed"] = 0.25
        record.write_text(json.dumps(marked))
        assert player.check(config, tree, 7, 100, tmp_path).levels["deterministic"][1] == 0.25
        # another seed, or a record that cannot be read, is played again and recorded anew
        other_seed = player.check(config, tree, 8, 100, tmp_path)
        assert other_seed.levels["deterministic"][1] == 1.0 and json.loads(record.read_text())["seed"] == 8
        record.write_text("{not json")
        assert player.check(config, tree, 8, 100, tmp_path) == other_seed
        assert json.loads(record.read_text())["levels"]["stoch3"]["episodes"] == 4
    finally:
        player.close()
