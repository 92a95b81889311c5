"""Records the pinned runs of ``racing-runs.json``: run with ``python tests/data/pinned/record.py``.

``runs``: for short runs of the racing presets, the configuration values, the
``config.toml`` the run wrote, and what the run folder held at its end (``log.csv``
without wall times, ``history.tsv``, ``best.json``, ``final.json``). ``configs``: the
whole ``config.toml`` that a run of each preset writes on a few tasks. The file is
written once, by the version whose behaviour it pins (0.1.0), and never again for the
same presets: later versions must repeat these runs from their ``config.toml``.
"""

from __future__ import annotations

import csv
import json
import tempfile
from pathlib import Path

import tomli_w

from evobt.gp.config import make_config
from evobt.learn import learn

SHORT = {"select_episodes": 200, "confirm_episodes": 200, "final_episodes": 100}
POLISH = {"polish_check": 2000, "polish_screen": 100}
RUNS = {
    "racing-s1-stoch3": {"preset": "racing", "faults": "stoch3", "generations": 40, "seed": 201, **SHORT},
    "plan-racing-s3-deterministic": {
        "preset": "plan-racing", "scenario": 3, "faults": "deterministic", "generations": 40, "seed": 202, **SHORT,
    },
    "plan-racing-polish-s1-stoch3": {
        "preset": "plan-racing-polish", "faults": "stoch3", "generations": 30, "seed": 203, **SHORT, **POLISH,
    },
    "plan-racing-polish-branches-s2-stoch3": {
        "preset": "plan-racing-polish-branches", "scenario": 2, "faults": "stoch3", "generations": 20, "seed": 204,
        **SHORT, **POLISH, "polish_quick_screen": 50,
    },
    "plan-alternatives-racing-polish-branches-s2-stoch3": {
        "preset": "plan-alternatives-racing-polish-branches", "scenario": 2, "faults": "stoch3", "generations": 20,
        "seed": 205, **SHORT, **POLISH, "polish_quick_screen": 50,
    },
    "plan-alternatives-racing-polish-branches-bricks": {
        "preset": "plan-alternatives-racing-polish-branches", "task": "bricks", "faults": "noisy", "generations": 15,
        "seed": 206, **SHORT, **POLISH, "polish_quick_screen": 50,
    },
    "default-s1-safety": {
        "faults": "safety", "delta": 150.0, "pool": "scenario1-safety", "generations": 30, "seed": 207,
        **SHORT, **POLISH, "polish_quick_screen": 50,
    },
}


def folder_record(folder: Path) -> dict[str, object]:
    with open(folder / "log.csv", newline="") as handle:
        log = [row[:-1] for row in csv.reader(handle)]
    return {
        "config_toml": (folder / "config.toml").read_text(),
        "log": log,
        "history": (folder / "history.tsv").read_text(),
        "best": json.loads((folder / "best.json").read_text()),
        "final": json.loads((folder / "final.json").read_text()),
    }


PRESETS = (
    "racing", "plan-racing", "plan-racing-polish", "plan-racing-polish-branches",
    "plan-alternatives-racing-polish-branches", "paper", "authors-code",
)
"""Presets whose whole ``config.toml`` (as ``evobt learn`` writes it, nothing overridden) is recorded too."""
WHOLE_CONFIG_SETTINGS = {
    "s1-stoch3": {"faults": "stoch3"},
    "s2-stoch3": {"scenario": 2, "faults": "stoch3"},
    "bricks-clutter-noisy": {"task": "bricks-clutter", "faults": "noisy"},
}


def main() -> None:
    records: dict[str, object] = {}
    configs = {
        f"{preset}-{where}": tomli_w.dumps(make_config({"preset": preset, **values}).to_dict())
        for preset in PRESETS
        for where, values in WHOLE_CONFIG_SETTINGS.items()
    }
    with tempfile.TemporaryDirectory() as scratch:
        for name, values in RUNS.items():
            folder = Path(scratch) / name
            learn(make_config(values), folder, quiet=True)
            records[name] = {"values": values, **folder_record(folder)}
            print(name, records[name]["best"]["text"])
    target = Path(__file__).with_name("racing-runs.json")
    target.write_text(json.dumps({"runs": records, "configs": configs}, indent=1) + "\n")


if __name__ == "__main__":
    main()
