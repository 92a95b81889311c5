"""Checkpoints of a learning run: a small checksummed snapshot plus two append-only logs.

The snapshot (generation, the search's own state, random state, counters) is rewritten
atomically; the fitness journal (every evaluation ever made) and ``log.csv`` only grow,
and the snapshot records how many bytes of each belong to it, with a SHA-256 of the
journal prefix. Resuming truncates both logs to those lengths, so whatever was written
after the snapshot is dropped and the run continues bit for bit. Two snapshots are
kept: if the newest is corrupt or truncated, the one before it is used.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.learn.files import atomic_write_bytes

FORMAT = "evobt-checkpoint-2"
CURRENT = "checkpoint.json"
PREVIOUS = "checkpoint.prev.json"
JOURNAL = "journal.tsv"


@dataclass
class Snapshot:
    generation: int
    search: dict[str, Any]
    rng_state: int
    episodes: int
    journal_bytes: int
    journal_sha256: str
    log_bytes: int
    history_bytes: int
    wall_s: float
    config: dict[str, Any]

    def to_json(self) -> bytes:
        body = {
            "format": FORMAT,
            "generation": self.generation,
            "search": self.search,
            "rng_state": self.rng_state,
            "episodes": self.episodes,
            "journal_bytes": self.journal_bytes,
            "journal_sha256": self.journal_sha256,
            "log_bytes": self.log_bytes,
            "history_bytes": self.history_bytes,
            "wall_s": self.wall_s,
            "config": self.config,
        }
        text = json.dumps(body, sort_keys=True)
        checksum = hashlib.sha256(text.encode()).hexdigest()
        return json.dumps({"sha256": checksum, "body": body}, sort_keys=True).encode()

    @classmethod
    def from_json(cls, data: bytes) -> Snapshot:
        """Parse and verify; raise ValueError on any damage."""
        outer = json.loads(data)
        body = outer["body"]
        text = json.dumps(body, sort_keys=True)
        if hashlib.sha256(text.encode()).hexdigest() != outer["sha256"]:
            raise ValueError("checksum mismatch")
        if body["format"] != FORMAT:
            raise ValueError(f"format {body['format']!r}, not {FORMAT!r} (written by another evobt version)")
        state = body["rng_state"]
        if isinstance(state, bool) or not isinstance(state, int) or not 0 <= state < 2**64:
            raise ValueError("bad random state")
        return cls(
            generation=int(body["generation"]),
            search=dict(body["search"]),
            rng_state=state,
            episodes=int(body["episodes"]),
            journal_bytes=int(body["journal_bytes"]),
            journal_sha256=str(body["journal_sha256"]),
            log_bytes=int(body["log_bytes"]),
            history_bytes=int(body["history_bytes"]),
            wall_s=float(body["wall_s"]),
            config=dict(body["config"]),
        )


class AppendOnlyFile:
    """A file that only grows: lines are buffered, appended on :meth:`flush`, and counted
    (bytes and a running SHA-256) so a snapshot can say how much of it belongs to it."""

    def __init__(self, path: Path, size: int = 0) -> None:
        self.path = path
        self.digest = hashlib.sha256()
        self.size = size
        self._buffer: list[str] = []

    def add_lines(self, lines: Iterable[str]) -> None:
        self._buffer.extend(lines)

    def flush(self) -> None:
        if not self._buffer:
            return
        data = "".join(self._buffer).encode()
        try:
            with open(self.path, "ab") as handle:
                handle.write(data)
        except OSError as exc:
            raise EvobtError(f"cannot write {self.path}: {exc.strerror or exc}") from None
        self.digest.update(data)
        self.size += len(data)
        self._buffer.clear()

    def cut_to(self, size: int) -> None:
        """Drop whatever was written after the first ``size`` bytes."""
        with open(self.path, "r+b") as handle:
            handle.truncate(size)
        self.size = size


class Journal(AppendOnlyFile):
    """The append-only record of evaluations: ``episode<TAB>fitness<TAB>tree``."""

    def add(self, entries: list[tuple[Tree, int, float]]) -> None:
        self.add_lines(f"{episode}\t{value!r}\t{tree_to_text(tree)}\n" for tree, episode, value in entries)

    def load(self, size: int, sha256: str) -> list[tuple[Tree, int, float]]:
        """Entries of the first ``size`` bytes, checked against ``sha256``; the rest is cut off."""
        with open(self.path, "rb") as handle:
            data = handle.read(size)
        if len(data) != size or hashlib.sha256(data).hexdigest() != sha256:
            raise ValueError("the fitness journal does not match the checkpoint")
        self.cut_to(size)
        self.digest = hashlib.sha256(data)
        entries = []
        for line in data.decode().splitlines():
            episode, value, text = line.split("\t")
            entries.append((tuple(text.split()), int(episode), float(value)))
        return entries


def _journal_matches(path: Path, snapshot: Snapshot) -> bool:
    try:
        with open(path, "rb") as handle:
            data = handle.read(snapshot.journal_bytes)
    except OSError:
        return False
    return len(data) == snapshot.journal_bytes and hashlib.sha256(data).hexdigest() == snapshot.journal_sha256


def write_snapshot(folder: Path, snapshot: Snapshot) -> None:
    current = folder / CURRENT
    data = snapshot.to_json()
    if current.exists():
        try:
            os.replace(current, folder / PREVIOUS)
        except OSError as exc:
            raise EvobtError(f"cannot write {folder / PREVIOUS}: {exc.strerror or exc}") from None
    atomic_write_bytes(current, data)


def read_snapshot(folder: Path) -> tuple[Snapshot, str]:
    """The newest intact snapshot and the name of its file."""
    problems = []
    for name in (CURRENT, PREVIOUS):
        path = folder / name
        if not path.exists():
            problems.append(f"{name} missing")
            continue
        try:
            snapshot = Snapshot.from_json(path.read_bytes())
        except (ValueError, KeyError, TypeError, IndexError, json.JSONDecodeError, UnicodeDecodeError) as exc:
            problems.append(f"{name} damaged ({exc})")
            continue
        if not _journal_matches(folder / JOURNAL, snapshot):
            problems.append(f"{name} does not match the fitness journal")
            continue
        return snapshot, name
    raise EvobtError(f"{folder}: no usable checkpoint ({'; '.join(problems)})")
