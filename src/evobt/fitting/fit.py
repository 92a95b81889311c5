"""``evobt model fit``: play exploratory trees in a detailed task and count a model from them."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

from evobt.fitting.explore import guiding_trees, schedule
from evobt.fitting.play import DetailedTask, record_episodes
from evobt.genome.tokens import Tree
from evobt.rng import mix64
from evobt.tasks.fitted.model import FittedModel, fit_model
from evobt.tasks.fitted.record import EpisodeLog

FIT_SEED_SALT = 0xF17_5EED


def fit_seed(seed: int) -> int:
    """The seed of a fit's detailed episodes: apart from the run's learning and final episodes."""
    return mix64(seed ^ FIT_SEED_SALT) >> 1


@dataclass
class Fit:
    model: FittedModel
    logs: list[EpisodeLog]
    guides: list[Tree]
    wall_s: float


def source_of(detailed: DetailedTask, faults: str, seed: int) -> dict[str, object]:
    return {"task": detailed.spec, "options": dict(detailed.options), "faults": faults, "seed": seed}


def exploratory_fit(detailed: DetailedTask, faults: str, seed: int, episodes: int, workers: int = 1,
                    given: Sequence[Tree] = ()) -> Fit:
    """A model from ``episodes`` detailed episodes of the guiding and random trees."""
    started = time.monotonic()
    task = detailed.load()
    shape = task.model_shape(faults)  # type: ignore[attr-defined]
    guides = guiding_trees(task, faults, shape.default_pool, given)
    jobs = schedule(guides, task.pools[shape.default_pool].leaves, episodes)
    logs = record_episodes(detailed, faults, jobs, fit_seed(seed), workers)
    model = fit_model(shape, logs, source_of(detailed, faults, seed))
    return Fit(model, logs, guides, time.monotonic() - started)
