"""Generation 0 from stepping stones, for a task where nothing shows the way.

Where a run would start from random trees only (no initial trees, no planning model)
and the configuration asks for it (``stepping_stones``), the search of
:mod:`evobt.gp.stepping_stones` runs first; its trees become the run's initial trees and
are recorded in ``config.toml``, as a plan is, so a resumed or repeated run starts from
them without searching again.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from evobt.genome.forms import tree_to_text
from evobt.gp.config import LearnConfig, with_overrides
from evobt.gp.stepping_stones import EPISODES, stepping_stones
from evobt.learn.progress import Progress
from evobt.tasks.base import SimulatorTask


def wants_stepping_stones(config: LearnConfig, task: object) -> bool:
    """Whether the run asks for stepping stones and would otherwise start from random trees only."""
    return (bool(config.stepping_stones) and not config.initial_trees and isinstance(task, SimulatorTask)
            and getattr(task, "planning_model", None) is None)


def with_stepping_stones(config: LearnConfig, quiet: bool) -> tuple[LearnConfig, dict[str, Any] | None]:
    """``config`` with the stepping stones as its initial trees, and what the search did
    (for ``meta.json``); ``config`` as it is, and None, where none are wanted or needed."""
    task = config.load_task()
    if not wants_stepping_stones(config, task):
        return config, None
    assert isinstance(task, SimulatorTask)
    vocabulary = task.pools[config.pool].vocabulary
    progress = Progress(1, enabled=not quiet)
    started = time.monotonic()
    found = stepping_stones(
        task, config.faults, vocabulary.conditions, vocabulary.actions, seed=config.seed,
        budget=config.stepping_stones, hand_on=config.population, initial_length=config.initial_length,
        control_probability=config.control_probability, condition_probability=config.condition_probability,
        tell=progress.stage,
    )
    progress.close()
    if found is None:
        return config, None
    record = {"episodes": found.episodes, "kinds_of_trees": found.cells, "fittest_completes": found.completes,
              "of_episodes": EPISODES, "trees": len(found.trees), "wall_s": round(time.monotonic() - started, 3)}
    if not quiet:
        print(f"random trees complete no episode; stepping stones: {found.cells} kinds of trees in "
              f"{found.episodes:,} episodes; the fittest completes "
              f"{found.completes} of {EPISODES}; {len(found.trees)} trees start the search", file=sys.stderr)
    texts = tuple(dict.fromkeys(tree_to_text(tree) for tree in found.trees))
    return with_overrides(config, initial_trees=texts), record
