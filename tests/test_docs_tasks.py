"""docs/tasks.md works as written: its blocks run in order in an empty folder.

A ```python block whose first line is ``# NAME.py`` is saved as that file; any other
```python block runs in one shared namespace; in a ```console block every ``$ evobt ...``
line runs as a command and must succeed.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

TUTORIAL = Path(__file__).resolve().parent.parent / "docs" / "tasks.md"
BLOCK = re.compile(r"^```(python|console)\n(.*?)^```", re.MULTILINE | re.DOTALL)
FILE_LINE = re.compile(r"# ([\w/]+\.py)\n")


def blocks() -> list[tuple[str, str]]:
    return [(match.group(1), match.group(2)) for match in BLOCK.finditer(TUTORIAL.read_text(encoding="utf-8"))]


def test_the_tutorial_has_a_module_python_and_commands() -> None:
    kinds = [kind for kind, _ in blocks()]
    assert kinds.count("python") >= 4 and kinds.count("console") >= 3
    module = blocks()[0][1]
    assert FILE_LINE.match(module)
    code_lines = [line for kind, text in blocks() if kind == "python" for line in text.splitlines()
                  if line.strip() and not line.lstrip().startswith("#")]
    assert len(code_lines) < 100


@pytest.fixture
def in_empty_folder(tmp_path: Path):
    before_path, before_modules = list(sys.path), set(sys.modules)
    here = Path.cwd()
    os.chdir(tmp_path)
    sys.path.insert(0, str(tmp_path))
    try:
        yield tmp_path
    finally:
        os.chdir(here)
        sys.path[:] = before_path
        for name in set(sys.modules) - before_modules:
            if name.startswith("cup_task"):
                del sys.modules[name]


def test_every_block_runs_in_order(in_empty_folder: Path) -> None:
    namespace: dict[str, object] = {"__name__": "tutorial"}
    printed = io.StringIO()
    for kind, text in blocks():
        if kind == "python":
            saved_as = FILE_LINE.match(text)
            if saved_as:
                (in_empty_folder / saved_as.group(1)).write_text(text, encoding="utf-8")
                continue
            with contextlib.redirect_stdout(printed):
                exec(compile(text, str(TUTORIAL), "exec"), namespace)
            continue
        for line in text.splitlines():
            if line.startswith("$ evobt "):
                command = shlex.split(line[len("$ evobt "):])
                result = subprocess.run([sys.executable, "-m", "evobt", *command], capture_output=True, text=True,
                                        cwd=in_empty_folder, timeout=300, check=False)
                assert result.returncode == 0, (line, result.stderr)
    output = printed.getvalue()
    assert "default_faults 'slipery' is not one of the fault levels (deterministic, slippery)" in output
    assert "completed 100%" in output or "completed 9" in output
    assert "f( cup_on_shelf? s( f( holding? s( cup_on_table? grasp ) ) place_on_shelf ) ) True" in output
    assert "'cup_on_floor?' true, only the world" in output and "it completes every sampled episode" in output
    assert (in_empty_folder / "runs" / "cup-cli" / "final.json").exists()
    assert (in_empty_folder / "experiments" / "cup" / "summary.md").exists()


def test_the_python_blocks_run_as_one_plain_script(tmp_path: Path) -> None:
    """As a user pastes them: one script with no ``__main__`` guard, run with ``python``,
    default workers; its run is the run of one process, bit for bit."""
    script = []
    for kind, text in blocks():
        saved_as = FILE_LINE.match(text) if kind == "python" else None
        if saved_as:
            (tmp_path / saved_as.group(1)).write_text(text, encoding="utf-8")
        elif kind == "python":
            script.append(text)
    (tmp_path / "tutorial.py").write_text("\n".join(script), encoding="utf-8")
    result = subprocess.run([sys.executable, "tutorial.py"], cwd=tmp_path, capture_output=True, text=True,
                            timeout=300, check=False)
    assert result.returncode == 0 and result.stderr == "", result.stderr
    assert "best fitness" in result.stdout
    config = tmp_path / "runs" / "cup" / "config.toml"
    assert tomllib.loads(config.read_text())["workers"] == 0
    one = subprocess.run([sys.executable, "-m", "evobt", "learn", "--config", str(config), "--workers", "1",
                          "--out", "runs/cup-1", "--quiet"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300, check=False)
    assert one.returncode == 0, one.stderr
    for name in ("best.json", "final.json", "history.tsv"):
        assert (tmp_path / "runs/cup" / name).read_bytes() == (tmp_path / "runs/cup-1" / name).read_bytes()
