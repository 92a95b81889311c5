"""Generation 0 from stepping stones, for a task where nothing shows the way.

Where a run would start from random trees only (no initial trees, no planning model)
and the configuration asks for it (``stepping_stones``), the search of
:mod:`evobt.gp.stepping_stones` runs first, on the run's workers; its trees become the run's initial trees and
are recorded in ``config.toml``, as a plan is, so a resumed or repeated run starts from
them without searching again. Such a run also pairs its races (``race_paired``,
:mod:`evobt.gp.racing.pairing`): a fitness paid at the end of a chain per item varies
most from one episode to the next, so a newcomer's few first episodes mislead most; and
its stopping rule's floor is lower (:data:`STONES_MIN_GENERATIONS`).
"""

from __future__ import annotations

import sys
import time
from typing import Any

from evobt.evaluate.scoring import make_task_scorer
from evobt.evaluate.workers import WorkerScorer, make_run_scorer
from evobt.genome.forms import tree_to_text
from evobt.gp.cache import BatchScorer
from evobt.gp.config import LearnConfig, with_overrides
from evobt.gp.presets import PRESETS
from evobt.gp.stepping_stones import EPISODES, WATCHED_ENGINE, stepping_stones
from evobt.learn.progress import Progress
from evobt.tasks.base import SimulatorTask

STONES_MIN_GENERATIONS = 300
"""The floor of the stopping rule where a run starts from stepping stones. The default's
1000 gives a young search time for its islands to restart; a run from stepping stones
starts from trees already searched for, and on the chores its record was set by
generation 120 to 230 and then stood for the 1000 generations (seed 1 of ``dishes`` and
``restock``), which took two thirds of the run."""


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
    run_scorer = make_run_scorer(config, task, engine=WATCHED_ENGINE)
    sent: list[WorkerScorer] = []

    def scorer_for(seed: int) -> BatchScorer:
        local = make_task_scorer(task, config.faults, seed, WATCHED_ENGINE)
        if isinstance(run_scorer, WorkerScorer):
            sent.append(run_scorer.for_stream((config.faults, seed), local))
            return sent[-1]
        return local

    try:
        if isinstance(run_scorer, WorkerScorer):  # its batches are small: started now, or they would all stay here
            run_scorer.workers.start()
        found = stepping_stones(
            task, config.faults, vocabulary.conditions, vocabulary.actions, seed=config.seed,
            budget=config.stepping_stones, archives=config.stepping_stones_archives, hand_on=config.population,
            initial_length=config.initial_length,
            control_probability=config.control_probability, condition_probability=config.condition_probability,
            scorer_for=scorer_for, tell=progress.stage,
        )
    finally:
        progress.close()
        if isinstance(run_scorer, WorkerScorer):
            run_scorer.workers.close()
    if found is None:
        return config, None
    record = {"episodes": found.episodes, "kinds_of_trees": found.cells, "fittest_completes": found.completes,
              "of_episodes": EPISODES, "archives": config.stepping_stones_archives, "found_by": found.found_by,
              "trees": len(found.trees), "wall_s": round(time.monotonic() - started, 3),
              "batches_on_workers": sum(scorer.sent_batches for scorer in sent)}
    if not quiet:
        print(f"random trees complete no episode; stepping stones: {found.cells} kinds of trees in "
              f"{found.episodes:,} episodes; the fittest completes "
              f"{found.completes} of {EPISODES}; {len(found.trees)} trees start the search", file=sys.stderr)
    texts = tuple(dict.fromkeys(tree_to_text(tree) for tree in found.trees))
    return with_overrides(config, initial_trees=texts, race_paired=True,
                          stop_min_generations=stones_floor(config)), record


def stones_floor(config: LearnConfig) -> int:
    """The stopping rule's floor in generations for a run from stepping stones: the
    preset's, but at most :data:`STONES_MIN_GENERATIONS` (a value the configuration sets
    itself stays)."""
    if config.stop_min_generations != PRESETS[config.preset].get("stop_min_generations"):
        return config.stop_min_generations
    return min(config.stop_min_generations, STONES_MIN_GENERATIONS)
