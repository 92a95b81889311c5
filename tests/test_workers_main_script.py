"""A user's script and the helper processes: a script is never run again inside a helper,
and a task defined in the script itself reaches the helpers only when importing the
script runs nothing else; otherwise the run scores in its own process, with one warning."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from evobt.evaluate.jobs import ScoringJob, refers_to_main
from evobt.evaluate.main_script import script_runs_on_import
from evobt.tasks.bricks import BricksTask


def runs_on_import(tmp_path: Path, source: str) -> str:
    script = tmp_path / "script.py"
    script.write_text(textwrap.dedent(source), encoding="utf-8")
    return script_runs_on_import(str(script))


def test_a_script_of_definitions_and_a_guard_runs_nothing_on_import(tmp_path: Path) -> None:
    assert runs_on_import(tmp_path, '''
        """A docstring."""
        import json
        from pathlib import Path
        LIMIT: int = 3
        NAMES = ("a", "b")

        class Task:
            size = len(NAMES)

        def main():
            print(json.dumps(LIMIT))

        if "__main__" == __name__:
            main()
    ''') == ""


@pytest.mark.parametrize(("source", "line"), [
    ("import os\nprint(os.getcwd())\n", 2),
    ("from pathlib import Path\nFOLDER = Path('runs')\n", 2),
    ("for k in range(3):\n    pass\n", 1),
    ("if __name__ != '__main__':\n    pass\n", 1),
])
def test_a_script_that_calls_anything_at_its_top_level_runs_code(tmp_path: Path, source: str, line: int) -> None:
    assert runs_on_import(tmp_path, source) == f"script.py runs code when imported (line {line})"


def test_a_script_that_cannot_be_parsed_is_not_imported(tmp_path: Path) -> None:
    assert runs_on_import(tmp_path, "def broken(:\n") == "script.py cannot be read"


class Scripted(BricksTask):
    """A task whose class a test places in ``__main__``."""


def test_a_task_pickled_from_the_main_script_is_told_apart(monkeypatch: pytest.MonkeyPatch) -> None:
    assert not refers_to_main(pickle.dumps(BricksTask()))
    assert not ScoringJob.of(BricksTask(), "bricks", "auto").needs_main
    monkeypatch.setattr(Scripted, "__module__", "__main__")
    monkeypatch.setattr(sys.modules["__main__"], "Scripted", Scripted, raising=False)
    assert refers_to_main(pickle.dumps(Scripted()))
    assert ScoringJob.of(Scripted(), "__main__:Scripted", "auto").needs_main


LEARN_TWICE = """
from pathlib import Path

from evobt.gp import make_config
from evobt.learn import learn
from evobt.tasks.bricks import BricksTask


class ScriptBricks(BricksTask):
    '''The brick task, defined in the main script.'''

{guard}print("the script runs", flush=True)
{indent}small = {{"task": "__main__:ScriptBricks", "faults": "noisy", "generations": 4, "seed": 2,
{indent}         "select_episodes": 100, "confirm_episodes": 100, "final_episodes": 60, "polish_screen": 30,
{indent}         "polish_check": 100, "tidy_episodes": 100}}
{indent}for workers, out in ((0, "runs/default"), (1, "runs/one")):
{indent}    learn(make_config({{**small, "workers": workers}}), Path(out), quiet=True)
"""


def learn_twice(tmp_path: Path, guarded: bool, *, from_stdin: bool = False) -> subprocess.CompletedProcess[str]:
    """A script that learns with the default workers and with one: both runs, its output."""
    source = LEARN_TWICE.format(guard='if __name__ == "__main__":\n    ' if guarded else "",
                                indent="    " if guarded else "")
    (tmp_path / "learn_twice.py").write_text(source, encoding="utf-8")
    command = [sys.executable, "-"] if from_stdin else [sys.executable, "learn_twice.py"]
    result = subprocess.run(command, input=source if from_stdin else None, cwd=tmp_path, capture_output=True,
                            text=True, timeout=300, check=False)
    assert result.returncode == 0, result.stderr
    for name in ("best.json", "final.json", "history.tsv"):
        assert (tmp_path / "runs/default" / name).read_bytes() == (tmp_path / "runs/one" / name).read_bytes()
    return result


def workers_of(tmp_path: Path) -> dict[str, object]:
    return json.loads((tmp_path / "runs/default/meta.json").read_text())["workers"]


def test_a_task_in_a_script_without_a_guard_is_scored_at_home_with_one_warning(tmp_path: Path) -> None:
    result = learn_twice(tmp_path, guarded=False)
    assert result.stdout.count("the script runs") == 1
    warning = ("warning: task '__main__:ScriptBricks' is defined in the main script, and learn_twice.py runs "
               "code when imported (line 12); put the task in a module of its own")
    assert result.stderr.startswith(warning) and result.stderr.count("\n") == 1, result.stderr
    assert workers_of(tmp_path)["batches_sent"] == 0 and "runs code" in str(workers_of(tmp_path)["unusable"])


def test_a_task_in_a_guarded_script_reaches_the_helpers(tmp_path: Path) -> None:
    result = learn_twice(tmp_path, guarded=True)
    assert result.stdout.count("the script runs") == 1 and result.stderr == ""
    assert int(workers_of(tmp_path)["batches_sent"]) > 0  # type: ignore[call-overload]


def test_a_task_in_a_program_read_from_standard_input_is_scored_at_home(tmp_path: Path) -> None:
    result = learn_twice(tmp_path, guarded=False, from_stdin=True)
    assert "the main program has no file that a worker process could import" in result.stderr
    assert result.stderr.count("\n") == 1 and "Traceback" not in result.stderr
