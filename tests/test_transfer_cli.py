"""``evobt transfer``: the JSON contract, a broken tree, the filmstrip, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
pytest.importorskip("mujoco")

from evobt.cli import main  # noqa: E402

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
NO_DOWN_BEFORE_PICK = FIG1.replace("down pick move_place place", "pick move_place down place")
SIDE_KEYS = {"success_rate", "ci95", "mean_time_s", "failures"}


def run_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict:
    assert main(["transfer", *args, "--json"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_json_contract_and_the_fig1_tree_succeeding_in_both(capsys: pytest.CaptureFixture[str]) -> None:
    report = run_json(capsys, FIG1, "--episodes", "2", "--seed", "5")
    assert set(report) == {"mujoco", "state_machine", "episodes"} and report["episodes"] == 2
    for side in ("mujoco", "state_machine"):
        summary = report[side]
        assert set(summary) == SIDE_KEYS
        assert summary["success_rate"] == 1.0
        lo, hi = summary["ci95"]
        assert 0.0 <= lo <= 1.0 == hi
        assert summary["mean_time_s"] > 30.0
        assert summary["failures"] == {}


def test_a_tree_without_down_before_pick_fails_in_mujoco(capsys: pytest.CaptureFixture[str]) -> None:
    report = run_json(capsys, NO_DOWN_BEFORE_PICK, "--episodes", "1")
    assert report["mujoco"]["success_rate"] == 0.0
    assert report["mujoco"]["mean_time_s"] is None
    assert report["mujoco"]["failures"]["pick"] >= 1
    assert report["state_machine"]["success_rate"] == 0.0


def _gl_works() -> bool:
    code = (
        "from evobt.sims.mujoco.lib import load_mujoco; mj = load_mujoco(); "
        "m = mj.MjModel.from_xml_string('<mujoco><worldbody><geom size=\"1\"/></worldbody></mujoco>'); "
        "mj.Renderer(m, 8, 8).close()"
    )
    return subprocess.run([sys.executable, "-c", code], capture_output=True, env=os.environ.copy()).returncode == 0


@pytest.mark.skipif(not _gl_works(), reason="no headless OpenGL backend (EGL or OSMesa) works here")
def test_render_saves_a_filmstrip_that_shows_the_scene(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    target = tmp_path / "film.png"
    assert main(["transfer", NO_DOWN_BEFORE_PICK, "--episodes", "1", "--render", str(target)]) == 0
    assert "filmstrip saved" in capsys.readouterr().out
    with Image.open(target) as image:
        assert image.format == "PNG" and image.width >= 640
        pixels = np.asarray(image.convert("RGB"), dtype=np.float64)
    assert pixels.std() > 20.0
    assert len(np.unique(pixels.reshape(-1, 3)[::97], axis=0)) > 50


@pytest.mark.parametrize(
    "args",
    [
        ["f( localise"],
        ["f( fly )"],
        [FIG1, "--episodes", "0"],
        [FIG1, "--faults", "stoch9"],
        [FIG1, "--scenario", "4"],
        [FIG1, "--seed", "-1"],
        [FIG1, "--render", "/no/such/dir/film.png"],
    ],
)
def test_bad_input_is_a_one_line_error_and_exit_2(args: list[str]) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "transfer", *args], capture_output=True, text=True, timeout=60
    )
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ")
