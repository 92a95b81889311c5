"""A user's own detailed task in robosuite (docs/tasks.md, "A detailed task in robosuite"):
the example's commands run as written, in a folder holding only its two files, and the
learned tree is confirmed in robosuite's Lift scene."""

from __future__ import annotations

import json
import re
import shlex
import shutil
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.rng import RandomStream
from evobt.sims.robosuite.link import play_in_robosuite
from support import run_cli

pytestmark = pytest.mark.xdist_group("robosuite")

DOCS = Path(__file__).resolve().parent.parent / "docs"
EXAMPLE = DOCS / "examples" / "robosuite_lift"


def _commands() -> list[list[str]]:
    section = DOCS.joinpath("tasks.md").read_text(encoding="utf-8").split("## A detailed task in robosuite")[1]
    block = re.search(r"```shell\n(.*?)```", section, re.DOTALL)
    assert block is not None
    return [shlex.split(line) for line in block.group(1).splitlines() if line.startswith("evobt ")]


@pytest.fixture
def lift_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A folder holding only the example's two files, as the current folder and on the path."""
    for name in ("lift_task.py", "lift_scene.py"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    monkeypatch.syspath_prepend(str(tmp_path))
    yield tmp_path
    sys.modules.pop("lift_task", None)


def test_the_docs_lift_task_learns_in_its_model_and_is_confirmed_in_robosuite(lift_folder: Path) -> None:
    evaluate, learn = _commands()
    assert evaluate[:4] == ["evobt", "evaluate", "--task", "lift_task:LiftInRobosuite"]  # checked by the learn too
    code, err = run_cli(*learn[1:])  # in this process, so the robosuite task is checked once for both runs
    assert code == 0, err
    final = json.loads((lift_folder / "runs" / "lift" / "final.json").read_text())
    confirmed = final["confirmed_in"]
    assert confirmed["task"] == "lift_task:LiftInRobosuite"
    assert set(confirmed["levels"]) == {"deterministic", "slippery"}
    assert confirmed["levels"]["deterministic"]["detailed"]["episodes"] == 4
    assert confirmed["levels"]["deterministic"]["detailed"]["success_rate"] == 1.0
    code, err = run_cli(*learn[1:-1], "runs/lift-2", "--workers", "2")
    assert code == 0, err  # robosuite's episodes on two worker processes, a robosuite child each
    on_two = json.loads((lift_folder / "runs" / "lift-2" / "final.json").read_text())
    assert on_two == final  # the same tree and figures, whatever the number of workers


def test_a_robosuite_task_that_cannot_be_found_is_a_one_line_error() -> None:
    with pytest.raises(EvobtError, match="a robosuite task is named 'module:NAME'"):
        play_in_robosuite("lift_scene", ("reach",), "deterministic", RandomStream(1))
    with pytest.raises(EvobtError, match="cannot find module 'no_such_scene'"):
        play_in_robosuite("no_such_scene:Scene", ("reach",), "deterministic", RandomStream(1))
