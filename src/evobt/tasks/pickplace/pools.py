"""Loading the node pools data file."""

from __future__ import annotations

import tomllib
from functools import cache
from pathlib import Path

from evobt.errors import EvobtError
from evobt.genome.tokens import Vocabulary
from evobt.tasks.base import Pool

__all__ = ["Pool", "default_pool_name", "pool", "pools"]


@cache
def pools() -> dict[str, Pool]:
    # Beside this module (importlib.resources would import tempfile, shutil and zipfile with it).
    text = Path(__file__).with_name("pools.toml").read_text(encoding="utf-8")
    table = tomllib.loads(text)
    return {
        name: Pool(name, entry["description"], Vocabulary(tuple(entry["conditions"]), tuple(entry["actions"])))
        for name, entry in table.items()
    }


def pool(name: str) -> Pool:
    try:
        return pools()[name]
    except KeyError:
        raise EvobtError(f"unknown pool {name!r}; known pools: {', '.join(pools())}") from None


def default_pool_name(scenario: int, faults: str) -> str:
    """The pool a run uses when none is named: the scenario's, with safe moves for safety."""
    if scenario == 1 and faults == "safety":
        return "scenario1-safety"
    return f"scenario{scenario}"
