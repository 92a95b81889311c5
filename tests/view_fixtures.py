"""Run folders for the tests of ``evobt view``: real runs, one damaged, one hostile."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

from evobt.gp.config import make_config
from evobt.learn import learn

QUICK = {"generations": 30, "final_episodes": 50, "workers": 1, "select_episodes": 50, "confirm_episodes": 50,
         "tidy_episodes": 0, "polish_edits": 0}
HOSTILE_TREE = "<script>window.pwned = 1</script>"


def make_runs(root: Path) -> dict[str, Path]:
    """Two finished runs of the paper's task, one of the dishes chore, a copy whose
    history holds a script, one whose meta.json and final.json are garbage, and a small
    experiment (five levels, two runs each)."""
    runs = {
        "stoch3-1": root / "paper" / "stoch3-1",
        "stoch3-2": root / "paper" / "stoch3-2",
        "dishes": root / "chores" / "dishes-1",
    }
    learn(make_config({**QUICK, "faults": "stoch3", "seed": 1}), runs["stoch3-1"], quiet=True)
    learn(make_config({**QUICK, "faults": "stoch3", "seed": 2, "preset": "racing"}), runs["stoch3-2"], quiet=True)
    learn(make_config({**QUICK, "task": "dishes", "faults": "noisy", "seed": 1, "stepping_stones": 0}),
          runs["dishes"], quiet=True)
    hostile = root / "odd" / "hostile"
    shutil.copytree(runs["stoch3-1"], hostile)
    with (hostile / "history.tsv").open("a") as handle:
        handle.write(f"31\t99999\t{HOSTILE_TREE}\n")
    (hostile / "meta.json").write_text(json.dumps({"status": "finished", "note": HOSTILE_TREE}))
    runs["hostile"] = hostile
    broken = root / "odd" / "broken"
    shutil.copytree(runs["stoch3-2"], broken)
    (broken / "meta.json").write_text("{ not json")
    (broken / "final.json").write_text("\x00\x01")
    with (broken / "log.csv").open("a") as handle:
        handle.write("31,12")  # a line still being written
    runs["broken"] = broken
    subprocess.run([sys.executable, "-m", "evobt", "experiment", "faults", "--runs", "2", "--generations", "10",
                    "--final-episodes", "20", "--jobs", "1", "--out", str(root / "experiments" / "faults")],
                   check=True, capture_output=True, timeout=300)
    runs["experiment"] = root / "experiments" / "faults"
    return runs


def log_rows(folder: Path) -> int:
    lines = (folder / "log.csv").read_text().split("\n")
    return len([line for line in lines[1:] if line and len(line.split(",")) == len(lines[0].split(","))])
