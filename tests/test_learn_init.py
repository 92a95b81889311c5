"""``evobt learn --init``: trees from every kind of source join generation 0, are recorded in
config.toml, reproduce and resume exactly, and every bad source is one line and exit 2."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.gp.config import make_config
from evobt.gp.racing.search import RacingSearch
from evobt.gp.search import SearchState
from evobt.gp.searches import make_search
from evobt.learn import last_population, learn, resume
from evobt.learn.session import LearningSession, RunFolder
from evobt.rng import RandomStream
from support import comparable, log_without_wall, run_cli

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
FIG1_JSON = json.dumps(FIG1.split())
FIG1_FITNESS = -15.1
"""The paper's Fig. 1 tree scores about -15.0 on scenario 1 deterministic; random trees score below -700."""
RANDOM_FITNESS = -700.0
OTHER = "s( localise up )"
QUICK = ["--faults", "deterministic", "--generations", "5", "--quiet"]


def learn_cli(*args: str) -> None:
    code, stderr = run_cli("learn", *args)
    assert code == 0, stderr


def log_rows(folder: Path) -> list[list[str]]:
    """log.csv without its header and wall times."""
    return log_without_wall(folder)[1:]


def first_best(folder: Path) -> float:
    return float(log_rows(folder)[0][2])


def recorded_trees(folder: Path) -> list[str]:
    return tomllib.loads((folder / "config.toml").read_text())["initial_trees"]


@pytest.fixture(scope="module")
def source_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished racing run started from Fig. 1: its last population holds Fig. 1's line."""
    folder = tmp_path_factory.mktemp("source") / "run"
    learn_cli("--init", FIG1, "--out", str(folder), *QUICK)
    return folder


# ----- each source lands in generation 0 -----


def test_without_init_generation_0_is_random(tmp_path: Path) -> None:
    learn_cli("--preset", "racing", "--out", str(tmp_path / "run"), *QUICK)
    assert first_best(tmp_path / "run") < RANDOM_FITNESS
    assert "initial_trees" not in tomllib.loads((tmp_path / "run" / "config.toml").read_text())
    assert "init_sources" not in json.loads((tmp_path / "run" / "meta.json").read_text())


@pytest.mark.parametrize("form", ["text", "json"])
def test_a_tree_in_text_or_json_form_joins_generation_0(tmp_path: Path, form: str) -> None:
    learn_cli("--init", FIG1 if form == "text" else FIG1_JSON, "--out", str(tmp_path / "run"), *QUICK)
    assert first_best(tmp_path / "run") >= FIG1_FITNESS
    assert (tmp_path / "run" / "history.tsv").read_text().splitlines()[1].split("\t")[0::2] == ["0", FIG1]
    assert recorded_trees(tmp_path / "run") == [FIG1]


@pytest.mark.parametrize("scenario", ["1", "3"])
def test_the_planned_tree_joins_generation_0(tmp_path: Path, scenario: str) -> None:
    from evobt.plan import make_plan
    from evobt.tasks.pickplace.task import PickPlaceTask

    plan = make_plan(PickPlaceTask(int(scenario)), faults="deterministic")
    learn_cli("--init", "plan", "--scenario", scenario, "--out", str(tmp_path / "run"), *QUICK)
    planned = make_task_scorer(make_config({"scenario": int(scenario)}).load_task(), "deterministic", 0)
    values, _ = planned([plan.tree], [0])
    assert first_best(tmp_path / "run") >= values[0] > RANDOM_FITNESS
    assert recorded_trees(tmp_path / "run") == [plan.text]


def test_the_plan_racing_preset_starts_from_the_plan_and_records_it(tmp_path: Path) -> None:
    from evobt.plan import make_plan
    from evobt.tasks.pickplace.task import PickPlaceTask

    planned = make_plan(PickPlaceTask(3), faults="stoch3").text
    config = make_config({"preset": "plan-racing", "scenario": 3, "faults": "stoch3"})
    assert config.initial_trees == (planned,) and config.search == "racing" and config.to_dict()["start_from_plan"]
    given = make_config({"preset": "plan-racing", "initial_trees": [OTHER]})
    assert given.initial_trees == (OTHER,)  # trees given are kept, nothing planned
    assert "start_from_plan" not in make_config({"preset": "racing"}).to_dict()
    learn_cli("--preset", "plan-racing", "--scenario", "3", "--out", str(tmp_path / "run"), *QUICK)
    recorded = tomllib.loads((tmp_path / "run" / "config.toml").read_text())
    assert recorded["initial_trees"] == [make_plan(PickPlaceTask(3), faults="deterministic").text]
    assert recorded["start_from_plan"] is True


def test_the_default_preset_plans_scenario_2_with_its_alternatives(tmp_path: Path) -> None:
    """The default plans every table of scenario 2 in turn; the plan-racing presets keep
    their one-table plan, and their config.toml has no plan_alternatives."""
    from evobt.plan import make_plan
    from evobt.tasks.pickplace.task import PickPlaceTask

    task = PickPlaceTask(2)
    default = make_config({"scenario": 2, "faults": "stoch3"})
    assert default.initial_trees == (make_plan(task, faults="stoch3", repair=True).text,) and default.plan_alternatives
    assert default.to_dict()["plan_alternatives"] is True
    for preset in ("plan-racing", "plan-racing-polish", "plan-racing-polish-branches"):
        older = make_config({"preset": preset, "scenario": 2, "faults": "stoch3"})
        assert older.initial_trees == (make_plan(task, faults="stoch3", alternatives=False).text,)
        assert "plan_alternatives" not in older.to_dict()
    learn_cli("--preset", "plan-racing", "--init", "plan", "--scenario", "2", "--out", str(tmp_path / "run"), *QUICK)
    assert recorded_trees(tmp_path / "run") == [make_plan(task, alternatives=False).text]  # --init plan: as the preset
    with pytest.raises(EvobtError, match="plan_alternatives must be true or false"):
        make_config({"plan_alternatives": "yes"})


def test_a_file_of_trees_joins_generation_0(tmp_path: Path) -> None:
    trees = tmp_path / "trees.txt"
    trees.write_text(f"# two trees, one of them twice\n\n{OTHER}\n   {FIG1_JSON}\n{FIG1}\n")
    learn_cli("--init", str(trees), "--out", str(tmp_path / "run"), *QUICK)
    assert first_best(tmp_path / "run") >= FIG1_FITNESS
    assert recorded_trees(tmp_path / "run") == [OTHER, FIG1]
    assert json.loads((tmp_path / "run" / "meta.json").read_text())["init_sources"] == [str(trees)]


def test_a_run_folder_gives_its_last_population_best_first(source_run: Path, tmp_path: Path) -> None:
    population = last_population(source_run)
    snapshot = json.loads((source_run / "checkpoint" / "checkpoint.json").read_text())["body"]
    means = {text: total / count for text, count, total, _ in snapshot["live"]}
    assert len(population) == len(means) > 30  # 4 islands of 30 and the hall of fame, less repeats
    assert [means[" ".join(tree)] for tree in population] == sorted(means.values(), reverse=True)
    learn_cli("--init", str(source_run), "--out", str(tmp_path / "run"), *QUICK)
    assert first_best(tmp_path / "run") >= FIG1_FITNESS
    assert recorded_trees(tmp_path / "run") == [" ".join(tree) for tree in population[:30]]


def test_a_run_folder_fills_the_room_the_other_sources_leave(source_run: Path, tmp_path: Path) -> None:
    best = " ".join(last_population(source_run)[0])
    learn_cli("--init", str(source_run), "--init", OTHER, "--init", best, "--population", "10",
              "--out", str(tmp_path / "run"), *QUICK)
    assert recorded_trees(tmp_path / "run") == [" ".join(tree) for tree in last_population(source_run)[:9]] + [OTHER]


@pytest.mark.parametrize("preset", ["paper", "authors-code", "racing"])
def test_every_search_starts_from_the_initial_trees(tmp_path: Path, preset: str) -> None:
    """Through the Python API; generation 0 scores each distinct tree once (deterministic)."""
    config = make_config({"preset": preset, "faults": "deterministic", "generations": 5,
                          "initial_trees": [FIG1, FIG1_JSON, OTHER]})
    assert config.initial_trees == (FIG1, OTHER)
    learn(config, tmp_path / "run", quiet=True)
    first = log_rows(tmp_path / "run")[0]
    assert float(first[2]) >= FIG1_FITNESS
    islands = 1 if config.search == "paper-gp" else config.islands
    assert int(first[1]) == islands * (config.population - 2) + 2


def test_racing_puts_the_trees_on_every_island_and_restarts_draw_random_trees_only() -> None:
    config = make_config({"faults": "deterministic", "initial_trees": [FIG1, OTHER]})
    task = config.load_task()
    vocabulary = task.pools[config.pool].vocabulary
    search = make_search(config, vocabulary.conditions, vocabulary.actions, make_task_scorer(task, config.faults, 0))
    assert isinstance(search, RacingSearch)
    state = search.start(time.monotonic)
    islands = state.extra.islands
    initial = set(config.initial_genomes)
    assert len(islands) == 4 and all(initial <= set(island.trees) for island in islands)
    assert all(len(set(island.trees)) == config.population for island in islands)
    search._restart(islands[1], RandomStream(7), state.cache, 1)
    assert not initial & set(islands[1].trees) and len(islands[1].trees) == config.population


RACING_BEFORE_INIT = [
    # log.csv of the racing search, stoch3, seed 5, recorded before initial trees existed
    ["0", "600", "-788.1940587606312", "-2506.1415329483843", "4"],
    ["1", "2510", "-787.1940587606312", "-943.9673229513573", "2"],
    ["2", "4340", "-787.1940587606312", "-800.2416428361574", "2"],
    ["3", "6120", "-787.1947080876607", "-788.6374640486025", "2"],
    ["4", "7765", "-787.1953215455795", "-791.6593576595634", "2"],
]


def test_without_initial_trees_the_racing_search_draws_as_before(tmp_path: Path) -> None:
    learn(make_config({"preset": "racing", "faults": "stoch3", "seed": 5, "generations": 5}), tmp_path / "run",
          quiet=True)
    assert log_rows(tmp_path / "run") == RACING_BEFORE_INIT


def test_without_initial_trees_the_configuration_is_written_as_before() -> None:
    config = make_config({"preset": "racing"})
    assert config.initial_trees == () and "initial_trees" not in config.to_dict()
    assert "start_from_plan" not in config.to_dict()
    assert make_config({"initial_trees": [OTHER]}).to_dict()["initial_trees"] == [OTHER]


# ----- reproduction -----


def test_config_reproduces_the_run_without_its_sources(tmp_path: Path) -> None:
    trees = tmp_path / "trees.txt"
    trees.write_text(f"{FIG1_JSON}\n{OTHER}\n")
    learn_cli("--init", str(trees), "--faults", "stoch3", "--generations", "20", "--seed", "2", "--quiet",
              "--out", str(tmp_path / "first"))
    assert recorded_trees(tmp_path / "first") == [FIG1, OTHER]
    trees.unlink()
    learn_cli("--config", str(tmp_path / "first" / "config.toml"), "--out", str(tmp_path / "again"), "--quiet")
    assert comparable(tmp_path / "again") == comparable(tmp_path / "first")


def test_init_replaces_the_trees_of_config(tmp_path: Path) -> None:
    learn_cli("--init", FIG1, "--out", str(tmp_path / "first"), *QUICK)
    learn_cli("--config", str(tmp_path / "first" / "config.toml"), "--init", OTHER, "--out", str(tmp_path / "other"),
              "--quiet")
    assert recorded_trees(tmp_path / "other") == [OTHER]


class Stop(Exception):
    """Ends a run between checkpoints, as a kill would."""


@pytest.mark.parametrize("preset", ["paper", "racing", "plan-racing-polish-branches"])
def test_a_run_with_initial_trees_stopped_between_checkpoints_resumes_exactly(tmp_path: Path, preset: str) -> None:
    values = {"preset": preset, "faults": "stoch3", "generations": 60, "seed": 4, "final_episodes": 50,
              "select_episodes": 100, "confirm_episodes": 100, "initial_trees": [FIG1, OTHER],
              "polish_screen": 20, "polish_check": 200}
    learn(make_config(values), tmp_path / "whole", quiet=True)

    def stop(state: SearchState) -> None:
        if state.generation == 45:
            raise Stop

    session = LearningSession(make_config(values), RunFolder(tmp_path / "stopped"), quiet=True,
                              checkpoint_generations=7, on_generation=stop)
    with pytest.raises(Stop):
        session.run(session.start_new())
    resume(tmp_path / "stopped", quiet=True)
    assert comparable(tmp_path / "stopped") == comparable(tmp_path / "whole")


def test_sigkill_then_resume_gives_the_files_of_an_uninterrupted_run(tmp_path: Path) -> None:
    """Killed twice with the readable engine, the uninterrupted run on the default one."""
    config_file = tmp_path / "small.toml"
    config_file.write_text('preset = "paper"\nfaults = "stoch3"\ngenerations = 150\nseed = 3\nfinal_episodes = 20\n')
    start = ["--config", str(config_file), "--init", FIG1, "--init", OTHER]
    learn_cli(*start, "--out", str(tmp_path / "whole"), "--quiet")
    folder = tmp_path / "killed"
    common = ["--quiet", "--checkpoint-every", "7", "--engine", "reference"]
    for pause, args in ((0.3, [*start, "--out", str(folder)]), (0.6, ["--resume", str(folder)])):
        process = subprocess.Popen([sys.executable, "-m", "evobt", "learn", *args, *common],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        deadline = time.monotonic() + 60
        while not (folder / "checkpoint" / "checkpoint.json").exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        time.sleep(pause)
        process.send_signal(signal.SIGKILL)
        process.wait()
    assert len(log_rows(folder)) < 150  # killed before the end
    done = subprocess.run([sys.executable, "-m", "evobt", "learn", "--resume", str(folder), *common],
                          capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    assert comparable(folder) == comparable(tmp_path / "whole")


# ----- bad input: one line, exit 2, before any work -----


def refused(tmp_path: Path, *args: str) -> str:
    """The one error line of ``learn`` with ``args``, checking that no run folder was made."""
    code, stderr = run_cli("learn", *args, "--out", str(tmp_path / "never"), *QUICK)
    lines = stderr.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), stderr
    assert not (tmp_path / "never").exists()
    return lines[0]


@pytest.mark.parametrize(
    ("tree", "expected"),
    [
        ("f( up", "--init: 'f(' at 0 is never closed"),
        ('["f(", "up"', "--init: the tree is not valid JSON"),
        ("f( pik up )", "--init: token 1 'pik' is not in the vocabulary; did you mean 'pick'?"),
        ("f( move_pick_s up )", "--init: token 1 'move_pick_s' is not in the pool of this run"),
        ("s( s( up ) down )", "--init: token 1 's(' is a Sequence directly under the Sequence at 0"),
        ("", "--init: the tree is empty"),
    ],
)
def test_a_bad_tree_is_refused_with_its_rule_and_position(tmp_path: Path, tree: str, expected: str) -> None:
    assert refused(tmp_path, "--init", tree, "--pool", "scenario1").startswith(f"error: {expected}")


def test_a_bad_line_of_a_file_is_refused_with_its_line(tmp_path: Path) -> None:
    trees = tmp_path / "trees.txt"
    trees.write_text(f"# fine, then not\n{FIG1}\n\nf( up move_pick_s )\n")
    assert refused(tmp_path, "--init", str(trees)) == (
        f"error: {trees}:4: token 2 'move_pick_s' is not in the pool of this run"
    )


def test_a_folder_that_is_not_a_run_is_refused(tmp_path: Path) -> None:
    (tmp_path / "empty").mkdir()
    assert refused(tmp_path, "--init", str(tmp_path / "empty")) == (
        f"error: {tmp_path / 'empty'} is not a run folder (no config.toml and checkpoint/)"
    )


def test_a_missing_file_is_refused(tmp_path: Path) -> None:
    missing = tmp_path / "trees.txt"
    assert refused(tmp_path, "--init", str(missing)) == f"error: --init {missing}: no such file or folder"


def test_a_file_that_cannot_be_read_is_refused(tmp_path: Path) -> None:
    binary = tmp_path / "trees.bin"
    binary.write_bytes(b"\xff\xfe\x00 f( up )")
    assert refused(tmp_path, "--init", str(binary)) == f"error: {binary}: not UTF-8 text"
    if os.geteuid() != 0:  # root reads any file
        locked = tmp_path / "locked.txt"
        locked.write_text(FIG1)
        locked.chmod(0)
        assert refused(tmp_path, "--init", str(locked)) == f"error: cannot read {locked}: Permission denied"


def test_more_trees_than_the_population_are_refused(tmp_path: Path) -> None:
    trees = [arg for leaf in ("up", "down", "pick", "place", "tuck") for arg in ("--init", leaf)]
    assert refused(tmp_path, *trees, "--init", "up", "--population", "4") == (
        "error: 5 initial trees, but the population holds 4"
    )


def test_init_does_not_go_with_resume(source_run: Path) -> None:
    code, stderr = run_cli("learn", "--resume", str(source_run), "--init", FIG1)
    assert code == 2 and "give no other run options" in stderr


def test_a_configuration_with_a_bad_tree_is_refused_in_one_line(tmp_path: Path) -> None:
    config_file = tmp_path / "bad.toml"
    config_file.write_text('faults = "deterministic"\ninitial_trees = ["f( up )", "f( up move_pick_s )"]\n')
    assert refused(tmp_path, "--config", str(config_file)) == (
        "error: initial_trees[1]: token 2 'move_pick_s' is not in the pool of this run"
    )
    for values, expected in (
        ({"initial_trees": "f( up )"}, "initial_trees must be a list of trees in text or JSON form"),
        ({"initial_trees": [3]}, "initial_trees[0] must be a tree in text or JSON form, not int"),
    ):
        with pytest.raises(EvobtError, match=re.escape(expected)):
            make_config(values)
