"""Run folders written by earlier versions repeat their runs: their ``config.toml`` is the contract.

``tests/data/pinned/racing-runs.json`` was recorded by evobt 0.1.0 (see ``record.py``
beside it): short runs of every racing preset, each with the ``config.toml`` it wrote and
its results, and the whole ``config.toml`` of full runs of every preset. A later version
may rename presets or change the default; these files must still load to the same
configuration, resume, and give the same run.
"""

from __future__ import annotations

import csv
import json
import tomllib
from pathlib import Path

import pytest

from evobt.gp.config import load_config_file, make_config, same_run
from evobt.version import __version__
from support import run_cli

RECORDED = json.loads((Path(__file__).parent / "data" / "pinned" / "racing-runs.json").read_text())


@pytest.mark.parametrize("name", sorted(RECORDED["configs"]))
def test_a_recorded_config_loads_to_the_configuration_it_records(name: str, tmp_path: Path) -> None:
    path = tmp_path / "config.toml"
    path.write_text(RECORDED["configs"][name])
    config = make_config(load_config_file(path))
    values = config.to_dict()
    recorded = tomllib.loads(RECORDED["configs"][name])
    assert {key: values[key] for key in recorded} == recorded
    added = {key: value for key, value in values.items() if key not in recorded}
    assert added == {"version": __version__, "workers": 0, "executor": "local", "ray_address": ""}
    assert same_run(recorded, config)


@pytest.mark.parametrize("name", sorted(RECORDED["runs"]))
def test_a_recorded_run_repeats_from_its_config_toml(name: str, tmp_path: Path) -> None:
    recorded = RECORDED["runs"][name]
    config_file = tmp_path / "recorded.toml"
    config_file.write_text(recorded["config_toml"])
    folder = tmp_path / "again"
    code, err = run_cli("learn", "--config", str(config_file), "--out", str(folder), "--quiet")
    assert code == 0, err
    written = tomllib.loads((folder / "config.toml").read_text())
    assert {key: written.pop(key) for key in ("version", "workers", "executor", "ray_address")} == {
        "version": __version__, "workers": 0, "executor": "local", "ray_address": "",
    }
    assert written == tomllib.loads(recorded["config_toml"])
    with open(folder / "log.csv", newline="") as handle:
        assert [row[:-1] for row in csv.reader(handle)] == recorded["log"]
    assert (folder / "history.tsv").read_text() == recorded["history"]
    assert json.loads((folder / "best.json").read_text()) == recorded["best"]
    assert json.loads((folder / "final.json").read_text()) == recorded["final"]


def test_a_config_that_names_its_version_is_complete_and_one_without_starts_from_its_preset(tmp_path: Path) -> None:
    path = tmp_path / "config.toml"
    path.write_text('preset = "default"\nseed = 3\n')
    from_preset = make_config(load_config_file(path))
    assert from_preset.polish_edits == 20 and from_preset.start_from_plan and from_preset.version == __version__
    path.write_text('preset = "default"\nseed = 3\nversion = "0.2.0"\n')
    complete = make_config(load_config_file(path))
    assert complete.polish_edits == 0 and not complete.start_from_plan and complete.search == "paper-gp"


def test_only_this_versions_presets_are_offered_and_earlier_names_still_run(tmp_path: Path) -> None:
    code, err = run_cli("learn", "--preset", "plan-racing-plish", "--out", str(tmp_path / "x"))
    assert code == 2 and "known presets: default, racing, paper, authors-code" in err
    code, err = run_cli(
        "learn", "--preset", "plan-racing", "--faults", "deterministic", "--generations", "3", "--quiet",
        "--out", str(tmp_path / "old"),
    )
    assert code == 0, err
    assert 'preset = "plan-racing"' in (tmp_path / "old" / "config.toml").read_text()
