"""The last population of a run folder, to start another run from (a "hot start").

A run folder keeps no population file of its own: its newest checkpoint snapshot names
the trees the search holds, with their cache entries (``Snapshot.live``), and a finished
run keeps its last snapshot. Those trees are the paper GP's population, or the racing
search's islands and hall of fame; they are ranked by their mean fitness over the
episodes the run scored them on, so that a run with room for fewer takes the best.
"""

from __future__ import annotations

import math
from pathlib import Path

from evobt.errors import EvobtError
from evobt.genome.tokens import Tree
from evobt.learn.checkpoint import Entry, read_snapshot


def last_population(path: Path) -> list[Tree]:
    """The trees the run in ``path`` held at its newest intact checkpoint, best mean first
    (equal means in the search's order)."""
    if not path.is_dir() or not (path / "config.toml").is_file() or not (path / "checkpoint").is_dir():
        raise EvobtError(f"{path} is not a run folder (no config.toml and checkpoint/)")
    snapshot, _ = read_snapshot(path / "checkpoint")
    ranked = sorted(snapshot.live, key=lambda entry: -_mean(entry))
    return [tree for tree, *_ in ranked]


def _mean(entry: Entry) -> float:
    _, count, total, _ = entry
    return total / count if count else -math.inf
