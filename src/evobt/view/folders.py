"""Run and experiment folders under a directory: found, summed up, read safely.

A folder is read, never written, and a run that is still learning is read as it is:
its last line of ``log.csv`` may be half written (left out), its ``final.json`` missing.
A file that cannot be read makes a one-line notice for that folder, never an error for
the rest.
"""

from __future__ import annotations

import json
import os
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.learn.lock import LOCK_NAME

MAX_FILE_BYTES = 50_000_000
"""Files larger than this are not read (a page must not load a disk into memory)."""
SKIPPED_DIRS = {"checkpoint", ".git", "__pycache__", ".venv", "node_modules"}


@dataclass(frozen=True)
class Found:
    """The folders under a root, as paths relative to it (POSIX form)."""

    runs: list[str]
    experiments: list[str]


def find_folders(root: Path) -> Found:
    """Every run folder (``config.toml`` beside ``meta.json`` or ``log.csv``) and every
    experiment folder (``experiment.json``) under ``root``, symlinks not followed."""
    runs: list[str] = []
    experiments: list[str] = []
    for here, dirs, files in os.walk(root, followlinks=False):
        dirs[:] = sorted(name for name in dirs if name not in SKIPPED_DIRS and not name.startswith("."))
        names = set(files)
        relative = Path(here).relative_to(root).as_posix()
        if "experiment.json" in names:
            experiments.append(relative)
        if "config.toml" in names and ({"meta.json", "log.csv"} & names):
            runs.append(relative)
    return Found(sorted(runs, key=_natural), sorted(experiments, key=_natural))


def _natural(path: str) -> list[Any]:
    """run-2 before run-10."""
    parts: list[Any] = []
    for piece in path.replace("-", "/").split("/"):
        parts.append((0, int(piece), "") if piece.isdigit() else (1, 0, piece))
    return parts


def read_text(path: Path) -> str:
    """A file's text, refused above :data:`MAX_FILE_BYTES`."""
    if path.stat().st_size > MAX_FILE_BYTES:
        raise EvobtError(f"{path.name} is larger than {MAX_FILE_BYTES // 1_000_000} MB")
    return path.read_text(encoding="utf-8", errors="replace")


def read_json(path: Path) -> Any:
    try:
        return json.loads(read_text(path))
    except json.JSONDecodeError as exc:
        raise EvobtError(f"{path.name} is not JSON ({exc.msg}, line {exc.lineno})") from None


def read_config(folder: Path) -> dict[str, Any]:
    try:
        return tomllib.loads(read_text(folder / "config.toml"))
    except tomllib.TOMLDecodeError as exc:
        raise EvobtError(f"config.toml is not TOML ({exc})") from None


def read_log(folder: Path) -> list[dict[str, float]]:
    """``log.csv`` as rows of numbers; a last line still being written is left out."""
    path = folder / "log.csv"
    if not path.exists():
        return []
    text = read_text(path)
    lines = text.split("\n")
    if not lines or not lines[0]:
        return []
    header = lines[0].split(",")
    complete = lines[1:-1] if not text.endswith("\n") else lines[1:]
    rows = []
    for line in complete:
        cells = line.split(",")
        if len(cells) != len(header):
            continue
        try:
            rows.append({name: float(cell) for name, cell in zip(header, cells, strict=True)})
        except ValueError:
            continue
    return rows


def read_history(folder: Path) -> list[dict[str, Any]]:
    """``history.tsv``: each new best tree, with its generation and episodes."""
    path = folder / "history.tsv"
    if not path.exists():
        return []
    rows = []
    lines = read_text(path).split("\n")
    for line in lines[1:]:
        cells = line.split("\t")
        if len(cells) == 3 and cells[0].isdigit() and cells[1].isdigit():
            rows.append({"generation": int(cells[0]), "episodes": int(cells[1]), "tree": cells[2]})
    return rows


def is_live(folder: Path, meta: dict[str, Any]) -> bool:
    """Whether a run is still being written: it says so and its writer's lock file is there."""
    return meta.get("status") == "running" and (folder / LOCK_NAME).exists()


def summarize_run(root: Path, relative: str, log: list[dict[str, float]] | None = None) -> dict[str, Any]:
    """One row of the run table: what the run is, how it stands and what it found (``log``:
    its ``log.csv`` where the caller has read it already)."""
    folder = root / relative
    row: dict[str, Any] = {"path": relative, "notice": ""}
    try:
        config = read_config(folder)
        meta = read_json(folder / "meta.json") if (folder / "meta.json").exists() else {}
        final = read_json(folder / "final.json") if (folder / "final.json").exists() else None
    except (OSError, EvobtError) as exc:
        row["notice"] = f"cannot read this run: {exc}"
        return row
    row.update(
        task=str(config.get("task", "")), faults=str(config.get("faults", "")), search=str(config.get("search", "")),
        preset=str(config.get("preset", "")), seed=config.get("seed"),
        status="learning" if is_live(folder, meta) else str(meta.get("status", "unknown")),
        episodes=meta.get("episodes"), wall_s=meta.get("wall_s"),
    )
    if config.get("task") == "pickplace" and "scenario" in config:
        row["task"] = f"pickplace {config['scenario']}"
    if row["episodes"] is None:
        log = read_log(folder) if log is None else log
        row["episodes"] = int(log[-1]["episodes"]) if log else None
        row["wall_s"] = log[-1]["wall_s"] if log else None
    if isinstance(final, dict):
        row.update(success=final.get("success_rate"), success_ci95=final.get("success_ci95"),
                   fitness=final.get("fitness_mean"))
    elif row["status"] == "finished":
        row["notice"] = "final.json is missing"
    return row
