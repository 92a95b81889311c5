"""The result files of a run folder: best.json, curve.png, tree.png, final.json."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.gp.search import Conclusion
from evobt.learn.files import atomic_write_bytes, atomic_write_text
from evobt.stats import wilson_interval


@dataclass(frozen=True)
class CurvePoint:
    episodes: int
    best_fitness: float


def write_best(path: Path, conclusion: Conclusion, generation: int) -> None:
    """The reported tree; where the search confirmed it on unseen episodes, the interval
    of its fitness, its success rate and the stages of the final choice too."""
    tree = conclusion.tree
    body: dict[str, object] = {
        "tokens": list(tree),
        "text": tree_to_text(tree),
        "fitness": conclusion.fitness,
        "generation": generation,
        "evaluations": conclusion.episodes,
    }
    if conclusion.interval is not None:
        body["fitness_ci95"] = list(conclusion.interval)
    if conclusion.success_rate is not None:
        body["success_rate"] = conclusion.success_rate
        body["success_ci95"] = list(conclusion.success_interval or (0.0, 1.0))
    if conclusion.stages:
        body["final_choice"] = conclusion.stages
    atomic_write_text(path, json.dumps(body, indent=2) + "\n")


def write_final(
    path: Path,
    tree: Tree,
    fitness: list[float],
    completed: list[bool],
    faults: str,
    seed: int,
    confirmation: dict[str, Any] | None = None,
) -> None:
    """The reported tree on fresh episodes; with a confirmation in a detailed simulator,
    its success there and in the state machine, level by level, with their intervals."""
    successes = sum(completed)
    low, high = wilson_interval(successes, len(completed))
    body = {
        "text": tree_to_text(tree),
        "faults": faults,
        "episodes": len(fitness),
        "episode_seed": seed,
        "fitness_mean": math.fsum(fitness) / len(fitness),
        "success_rate": successes / len(completed),
        "success_ci95": [low, high],
    }
    if confirmation is not None:
        body["confirmed_in"] = {
            "task": confirmation["task"], "holds": confirmation["holds"],
            "holds_clearly": confirmation["chosen"]["holds_clearly"], "repaired": confirmation["repaired"],
            "levels": confirmation["chosen"]["levels"],
        }
    atomic_write_text(path, json.dumps(body, indent=2) + "\n")


def write_curve(path: Path, points: list[CurvePoint], title: str) -> None:
    """Best fitness against cumulative episodes, as in the paper's figures."""
    from evobt.learn.curve import render_curve

    png = render_curve([p.episodes for p in points], [p.best_fitness for p in points], title)
    atomic_write_bytes(path, png)


def write_tree_picture(path: Path, tree: Tree) -> None:
    from evobt.export.picture import write_png

    temporary = path.with_name(f".{path.name}.tmp.png")
    write_png(tree, temporary)
    temporary.replace(path)
