"""Helpers shared by the tests: the command in this process, and a run folder as comparable data."""

from __future__ import annotations

import contextlib
import csv
import io
import json
from pathlib import Path

from evobt.cli import main


def run_cli(*args: str) -> tuple[int, str]:
    """Run the command in this process; any exception escaping main() fails the test."""
    stderr = io.StringIO()
    with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(list(args))
        except SystemExit as exit_:
            code = int(exit_.code or 0)
    return code, stderr.getvalue()


def log_without_wall(folder: Path) -> list[list[str]]:
    """log.csv, header included, without its wall-time column."""
    with open(folder / "log.csv", newline="") as handle:
        return [row[:-1] for row in csv.reader(handle)]


def comparable(folder: Path) -> dict[str, object]:
    """Everything a run folder holds except wall times and meta.json's record of the run."""
    snapshot = json.loads((folder / "checkpoint" / "checkpoint.json").read_text())["body"]
    snapshot.pop("wall_s")
    snapshot.pop("log_bytes")  # the length of log.csv, whose wall_s column varies in width
    return {
        "files": sorted(path.name for path in folder.iterdir()),
        "checkpoints": sorted(path.name for path in (folder / "checkpoint").iterdir()),
        "log": log_without_wall(folder),
        **{name: (folder / name).read_text() for name in ("history.tsv", "best.json", "final.json", "config.toml")},
        "snapshot": snapshot,
    }
