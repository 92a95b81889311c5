"""A run that learns nothing says so: before it starts (random trees complete no episode)
and at its end (the learned tree completes less than the level), on stderr and in
meta.json, naming what would help; neither check changes the run."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from evobt.engine import Condition
from evobt.engine.leaves import CheckedAction
from evobt.genome import Vocabulary, tree_length
from evobt.gp.config import make_config
from evobt.learn import completion
from evobt.learn.completion import COMPLETION_LEVEL, final_warning, random_trees_check
from evobt.learn.session import learn
from evobt.tasks import EpisodeOutcome, Pool, SimulatorTask, load_task

QUICK = ["--preset", "paper", "--generations", "3", "--workers", "1"]


class Button:
    def __init__(self) -> None:
        self.pressed = False


class ButtonTask(SimulatorTask):
    """One press completes it: random trees that hold the action complete their episodes."""

    name = "button"
    vocabulary = Vocabulary(("pressed?",), ("press", "wait"))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = {"deterministic": None}
    default_faults = "deterministic"

    def reset(self, faults, stream) -> Button:
        return Button()

    def make_behavior(self, token, world):
        if token == "pressed?":
            return Condition(lambda: world.pressed)
        if token == "press":
            return CheckedAction(lambda: world.pressed, lambda: True, lambda: setattr(world, "pressed", True) or True)
        return CheckedAction(lambda: False, lambda: True, lambda: True)

    def outcome(self, world, tree, ticks) -> EpisodeOutcome:
        return EpisodeOutcome(10.0 * world.pressed - tree_length(tree), world.pressed, 0, ticks)


def run_cli(tmp_path: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "evobt", "learn", *args], capture_output=True, text=True,
                          cwd=tmp_path, timeout=300)


def test_a_run_that_learns_nothing_says_so_before_and_after_on_stderr_and_in_meta(tmp_path: Path) -> None:
    done = run_cli(tmp_path, "--task", "dishes", "--seed", "1", *QUICK, "--out", "run")
    assert done.returncode == 0, done.stderr
    lines = [line for line in done.stderr.splitlines() if line.startswith(("note:", "warning:"))]
    assert len(lines) == 2, done.stderr
    assert lines[0].startswith("note: 301 random trees of pool 'all' complete none of their 1201 episodes of 'dishes'")
    assert lines[1].startswith("warning: the learned tree completes none of its 1000 fresh episodes (the run stopped:")
    for line in lines:
        assert "declaring the actions' preconditions and effects" in line and "a longer budget" in line
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert meta["warnings"] == lines
    assert json.loads((tmp_path / "run" / "final.json").read_text())["success_rate"] == 0


def test_quiet_keeps_stderr_clear_and_meta_json_still_records(tmp_path: Path) -> None:
    done = run_cli(tmp_path, "--task", "dishes", "--seed", "1", *QUICK, "--quiet", "--out", "run")
    assert done.returncode == 0 and done.stderr == ""
    assert len(json.loads((tmp_path / "run" / "meta.json").read_text())["warnings"]) == 2


def test_a_run_that_learns_says_nothing(tmp_path: Path) -> None:
    config = make_config({"task": "tests.test_learn_completion:ButtonTask", "preset": "paper", "generations": 3,
                          "final_episodes": 50, "workers": 1})
    learn(config, tmp_path / "run", quiet=True)
    meta = json.loads((tmp_path / "run" / "meta.json").read_text())
    assert "warnings" not in meta
    assert random_trees_check(config, ButtonTask()) is None


def test_the_checks_do_not_change_the_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = make_config({"task": "dishes", "preset": "paper", "generations": 5, "final_episodes": 50, "seed": 3,
                          "workers": 1})
    learn(config, tmp_path / "checked", quiet=True)
    monkeypatch.setattr(completion, "random_trees_check", lambda *args, **kwargs: None)
    learn(config, tmp_path / "unchecked", quiet=True)
    for name in ("history.tsv", "final.json"):
        assert (tmp_path / "checked" / name).read_text() == (tmp_path / "unchecked" / name).read_text()
    assert "warnings" in json.loads((tmp_path / "checked" / "meta.json").read_text())


def test_the_final_warning_starts_below_the_level_and_names_the_planning_model_only_where_none_is() -> None:
    dishes, microwave = load_task("dishes"), load_task("microwave")
    assert final_warning(dishes, COMPLETION_LEVEL, 1000, "best tree settled") is None
    low = final_warning(dishes, 0.04, 1000, "best tree settled")
    assert low is not None and "completes only 0.040 of its 1000 fresh episodes" in low
    assert "best tree settled" in low and "preconditions and effects" in low
    none = final_warning(microwave, 0.0, 200, "episode budget spent")
    assert none is not None and "completes none of its 200" in none and "preconditions" not in none
    assert "\n" not in none
