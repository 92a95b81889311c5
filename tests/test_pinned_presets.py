"""The paper's presets never change behaviour: short runs match the logs recorded for them.

``tests/data/pinned/paper-runs.json`` holds, for a few short runs of ``--preset paper``
and ``--preset authors-code``, every ``log.csv`` row (wall time aside), ``best.json`` and
``final.json``, recorded before any other search existed. A change that moves a single
random draw of those presets fails here.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from evobt.gp.config import make_config
from evobt.learn import learn

PINNED = json.loads((Path(__file__).parent / "data" / "pinned" / "paper-runs.json").read_text())


@pytest.mark.parametrize("name", sorted(PINNED))
def test_a_paper_preset_run_matches_its_recorded_log(name: str, tmp_path: Path) -> None:
    recorded = PINNED[name]
    folder = tmp_path / name
    learn(make_config(recorded["values"]), folder, quiet=True)
    with open(folder / "log.csv", newline="") as handle:
        rows = [row[:-1] for row in csv.reader(handle)]
    assert rows == recorded["log"]
    assert json.loads((folder / "best.json").read_text()) == recorded["best"]
    assert json.loads((folder / "final.json").read_text()) == recorded["final"]
