"""A tree argument that names a run folder stands for the tree the run reports."""

from __future__ import annotations

import json
from pathlib import Path

from evobt.errors import EvobtError


def tree_text(text: str) -> str:
    """``text`` itself, or, when it names a run folder, the tree the run reports (``best.json``)."""
    if not text.strip():  # Path("") is the current folder, an empty tree is not
        return text
    folder = Path(text)
    try:
        if not folder.is_dir():
            return text
    except OSError:  # a tree's text too long for a file name
        return text
    try:
        return json.dumps(json.loads((folder / "best.json").read_text(encoding="utf-8"))["tokens"])
    except (OSError, ValueError, KeyError, TypeError):
        raise EvobtError(f"{folder} is a folder without a readable best.json (not a finished run?)") from None
