"""Checkpoints of a learning run: a small checksummed snapshot plus two append-only files.

The snapshot (generation, the search's own state, random state, counters, and the
cached evaluations of the genomes the search still holds) is rewritten atomically.
``genomes.bin`` and ``log.csv`` only grow, and the snapshot records how many bytes of
each belong to it, with a SHA-256 of the genome file's prefix. Resuming truncates both
to those lengths, so whatever was written after the snapshot is dropped and the run
continues bit for bit. Two snapshots are kept: if the newest is damaged, or the genome
file no longer matches it, the one before it is used.

``genomes.bin`` is what the fitness cache needs beyond the snapshot. Offspring are never
genomes scored before (in every preset), so of a genome that has left the search only
the fact that it was scored still matters, and the file holds only its key: one block
per checkpoint, the genomes evaluated since the last one, each token one character of
the snapshot's token table, sorted, zlib-compressed (about 3 bytes a genome). The
genomes a search may come back to (``Search.may_return``: all of them in the paper's GP
with ``fresh_offspring = false``, the trees of the initial length in the racing search)
get blocks of whole cache entries (count, sum, sum of squares) instead; a later entry of
a genome replaces an earlier one. The last snapshot of a finished search needs no genome
file, as nothing is bred after it: the file and the previous snapshot are then removed.
"""

from __future__ import annotations

import hashlib
import json
import os
import struct
import zlib
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.genome.tokens import Tree
from evobt.learn.files import atomic_write_bytes

FORMAT = "evobt-checkpoint-4"
CURRENT = "checkpoint.json"
PREVIOUS = "checkpoint.prev.json"
GENOMES = "genomes.bin"

Entry = tuple[Tree, int, float, float]
"""A genome's cache entry: (genome, evaluations, sum, sum of squares)."""

_LENGTH = struct.Struct("<I")
_ENTRY = struct.Struct("<qdd")
_KEYS = b"K"
_ENTRIES = b"E"


@dataclass
class Snapshot:
    generation: int
    search: dict[str, Any]
    rng_state: int
    episodes: int
    live: list[Entry]
    """The cache entries of the genomes the search still holds (``Search.live_trees``)."""
    tokens: list[str]
    """The token table of ``genomes.bin``'s keys."""
    genomes: tuple[int, str] | None
    """Bytes of ``genomes.bin`` that belong to this snapshot and their SHA-256; None when not needed."""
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
            "live": [[" ".join(tree), count, total, square] for tree, count, total, square in self.live],
            "tokens": self.tokens,
            "genomes": None if self.genomes is None else {"bytes": self.genomes[0], "sha256": self.genomes[1]},
            "log_bytes": self.log_bytes,
            "history_bytes": self.history_bytes,
            "wall_s": self.wall_s,
            "config": self.config,
        }
        text = json.dumps(body, sort_keys=True)
        checksum = hashlib.sha256(text.encode()).hexdigest()
        return json.dumps({"sha256": checksum, "body": body}, sort_keys=True).encode()

    @classmethod
    def from_body(cls, body: dict[str, Any]) -> Snapshot:
        """The snapshot of a verified body of this format; raise ValueError (or KeyError, TypeError) on damage."""
        state = body["rng_state"]
        if isinstance(state, bool) or not isinstance(state, int) or not 0 <= state < 2**64:
            raise ValueError("bad random state")
        genomes = body["genomes"]
        return cls(
            generation=int(body["generation"]),
            search=dict(body["search"]),
            rng_state=state,
            episodes=int(body["episodes"]),
            live=[(tuple(str(text).split()), int(count), float(total), float(square))
                  for text, count, total, square in body["live"]],
            tokens=[str(token) for token in body["tokens"]],
            genomes=None if genomes is None else (int(genomes["bytes"]), str(genomes["sha256"])),
            log_bytes=int(body["log_bytes"]),
            history_bytes=int(body["history_bytes"]),
            wall_s=float(body["wall_s"]),
            config=dict(body["config"]),
        )


def _verified_body(data: bytes) -> dict[str, Any]:
    """The body of a snapshot file whose checksum holds; raise ValueError otherwise."""
    outer = json.loads(data)
    if not isinstance(outer, dict) or not isinstance(outer.get("body"), dict):
        raise ValueError("not a snapshot")
    body = outer["body"]
    text = json.dumps(body, sort_keys=True)
    if hashlib.sha256(text.encode()).hexdigest() != outer.get("sha256"):
        raise ValueError("checksum mismatch")
    return body


class AppendOnlyFile:
    """A file that only grows: data is buffered, appended on :meth:`flush`, and counted
    (bytes and a running SHA-256) so a snapshot can say how much of it belongs to it."""

    def __init__(self, path: Path, size: int = 0) -> None:
        self.path = path
        self.digest = hashlib.sha256()
        self.size = size
        self._buffer: list[bytes] = []

    def add_lines(self, lines: Iterable[str]) -> None:
        self._buffer.append("".join(lines).encode())

    def flush(self) -> None:
        if not self._buffer:
            return
        data = b"".join(self._buffer)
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
        with open(self.path, "ab") as handle:
            handle.truncate(size)
        self.size = size


class GenomeFile(AppendOnlyFile):
    """``genomes.bin``: blocks of genome keys or of cache entries (see the module's text).

    A block is its length (4 bytes, little-endian) and a zlib stream of: ``K`` and the
    sorted keys joined by NUL, or ``E``, the number of entries (4 bytes), each entry's
    count (int64) sum and sum of squares (float64), then the keys in the same order. A
    key is the genome with token ``k`` of the table written as character ``k + 1``
    (UTF-8), so keys never contain NUL.
    """

    def __init__(self, path: Path, tokens: Sequence[str]) -> None:
        super().__init__(path)
        self._codes = {token: chr(index + 1) for index, token in enumerate(tokens)}
        self._tokens = {code: token for token, code in self._codes.items()}

    def _key(self, tree: Tree) -> str:
        return "".join(map(self._codes.__getitem__, tree))

    def _add_block(self, payload: bytes) -> None:
        packed = zlib.compress(payload, 5)  # on these keys, the size of level 6 in half its time
        self._buffer.append(_LENGTH.pack(len(packed)) + packed)

    def add_keys(self, genomes: Iterable[Tree]) -> None:
        """A block of the genomes' keys (nothing when there are none); sorted, as they compress best so."""
        code = self._codes.__getitem__
        keys = sorted(["".join(map(code, tree)) for tree in genomes])
        if keys:
            self._add_block(_KEYS + "\0".join(keys).encode())

    def add_entries(self, entries: Iterable[Entry]) -> None:
        """A block of whole cache entries, ordered by key (nothing when there are none)."""
        keyed = sorted((self._key(tree), count, total, square) for tree, count, total, square in entries)
        if keyed:
            values = b"".join(_ENTRY.pack(count, total, square) for _, count, total, square in keyed)
            keys = "\0".join(key for key, *_ in keyed).encode()
            self._add_block(_ENTRIES + _LENGTH.pack(len(keyed)) + values + keys)

    def load(self, size: int, sha256: str) -> tuple[list[Tree], list[Entry]]:
        """(genomes of key blocks, entries of entry blocks in file order) of the first
        ``size`` bytes, checked against ``sha256``; the rest of the file is cut off."""
        data = _read_prefix(self.path, size)
        if data is None or hashlib.sha256(data).hexdigest() != sha256:
            raise EvobtError(f"{self.path} does not match the checkpoint")
        try:
            scored, entries = self._decode(data)
        except (ValueError, KeyError, struct.error, zlib.error) as exc:
            raise EvobtError(f"{self.path} is damaged ({exc})") from None
        self.cut_to(size)
        self.digest = hashlib.sha256(data)
        return scored, entries

    def _decode(self, data: bytes) -> tuple[list[Tree], list[Entry]]:
        scored: list[Tree] = []
        entries: list[Entry] = []
        tokens = self._tokens.__getitem__
        position = 0
        while position < len(data):
            (length,) = _LENGTH.unpack_from(data, position)
            position += _LENGTH.size + length
            if position > len(data):
                raise ValueError("a block runs past the end")
            payload = zlib.decompress(data[position - length : position])
            kind, body = payload[:1], payload[1:]
            if kind == _KEYS:
                scored.extend(tuple(map(tokens, key)) for key in body.decode().split("\0"))
            elif kind == _ENTRIES:
                (count,) = _LENGTH.unpack_from(body)
                end = _LENGTH.size + count * _ENTRY.size
                keys = body[end:].decode().split("\0")
                if len(keys) != count:
                    raise ValueError("entry count mismatch")
                values = _ENTRY.iter_unpack(body[_LENGTH.size : end])
                entries.extend((tuple(map(tokens, key)), *value) for key, value in zip(keys, values, strict=True))
            else:
                raise ValueError(f"unknown block kind {kind!r}")
        return scored, entries


def _read_prefix(path: Path, size: int) -> bytes | None:
    """The first ``size`` bytes of ``path``, or None if it is missing or shorter."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(size)
    except FileNotFoundError:
        data = b""
    except OSError:
        return None
    return data if len(data) == size else None


def _genomes_match(path: Path, genomes: tuple[int, str]) -> bool:
    data = _read_prefix(path, genomes[0])
    return data is not None and hashlib.sha256(data).hexdigest() == genomes[1]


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
    """The newest intact snapshot and the name of its file.

    A snapshot of another checkpoint format (another evobt version) stops at once with
    one line that says so: its folder cannot be resumed by this version.
    """
    problems = []
    for name in (CURRENT, PREVIOUS):
        path = folder / name
        if not path.exists():
            problems.append(f"{name} missing")
            continue
        try:
            body = _verified_body(path.read_bytes())
        except (ValueError, UnicodeDecodeError) as exc:
            problems.append(f"{name} damaged ({exc})")
            continue
        if body.get("format") != FORMAT:
            raise EvobtError(
                f"{folder.parent} was written by another evobt version (checkpoint format {body.get('format')!r}; "
                f"this version resumes {FORMAT!r}); learn it again in a new folder"
            )
        try:
            snapshot = Snapshot.from_body(body)
        except (ValueError, KeyError, TypeError, IndexError) as exc:
            problems.append(f"{name} damaged ({type(exc).__name__}: {exc})")
            continue
        if snapshot.genomes is not None and not _genomes_match(folder / GENOMES, snapshot.genomes):
            problems.append(f"{name} does not match {GENOMES}")
            continue
        return snapshot, name
    raise EvobtError(f"{folder}: no usable checkpoint ({'; '.join(problems)})")
