"""Scores of the authors' original code, reproduced by the readable reference engine.

The trees and numbers come from ``reference-values.json`` (deterministic: 20 episodes with
the spread that sensor noise causes; stoch3, stoch4 and safety with delta 150: 200
episodes) and from the table of the core issue (deterministic, tolerance 0.05). Means are
compared within a few standard errors of the difference of two sample means; all seeds
are fixed, so a pass or a failure is reproducible.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from evobt import evaluate

VALUES = json.loads((Path(__file__).parent / "data" / "reference-values.json").read_text(encoding="utf-8"))
STOCHASTIC = (
    [("stoch3", 0.0, entry) for entry in VALUES["stoch3"]]
    + [("stoch4", 0.0, entry) for entry in VALUES["stoch4"]]
    + [("safety", 150.0, entry) for entry in VALUES["safety_delta150"]]
)
STOCHASTIC_EPISODES = 1000
Z_LIMIT = 4.0


def short(tree: str) -> str:
    return tree if len(tree) <= 40 else tree[:37] + "..."


@pytest.mark.parametrize("entry", VALUES["deterministic"], ids=lambda e: short(e["tree"]))
def test_deterministic_reference_values(entry: dict) -> None:
    result = evaluate(entry["tree"], episodes=20, engine="reference")
    low, high = entry["fitness_min"], entry["fitness_max"]
    if high == low:
        assert result.fitness_mean == pytest.approx(entry["fitness_mean"], rel=1e-9)
    else:
        assert low <= result.fitness_mean <= high
        # a range of 20 draws is about 3.7 standard deviations of one episode
        sigma = (high - low) / 3.7
        standard_error = sigma * math.sqrt(2 / 20)
        assert abs(result.fitness_mean - entry["fitness_mean"]) <= Z_LIMIT * standard_error
    assert result.completed_fraction == entry["completed_fraction"]


@pytest.mark.parametrize(
    ("faults", "delta", "entry"),
    STOCHASTIC,
    ids=lambda value: short(value["tree"]) if isinstance(value, dict) else None,
)
def test_stochastic_reference_values(faults: str, delta: float, entry: dict) -> None:
    result = evaluate(entry["tree"], faults=faults, delta=delta, episodes=STOCHASTIC_EPISODES, engine="reference")
    standard_error = math.sqrt(
        entry["fitness_std"] ** 2 / entry["episodes"] + result.fitness_std**2 / STOCHASTIC_EPISODES
    )
    difference = result.fitness_mean - entry["fitness_mean"]
    if standard_error == 0.0:
        assert result.fitness_mean == pytest.approx(entry["fitness_mean"], rel=1e-9)
    else:
        assert abs(difference) <= Z_LIMIT * standard_error, f"z = {difference / standard_error:.2f}"
    assert abs(result.completed_fraction - entry["completed_fraction"]) <= 0.1


ISSUE_TABLE = [
    ("f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )", 1, -15.014),
    (
        "f( task_done? s( localise up f( have_block? s( tuck move_pick_s ) ) down pick move_place_s place ) )",
        1,
        -25.014,
    ),
    (
        "f( task_done? s( up f( have_block? s( localise table1_visited? move_pick0 ) s( tuck table2_visited? "
        "f( move_pick1 ) ) move_pick2 ) down pick move_place place ) )",
        2,
        -24.194,
    ),
    (
        "f( task_done? s( up localise f( have_block? s( tuck cube0_placed? move_pick2 ) s( cube1_placed? move_pick0 ) "
        "move_pick1 ) down pick move_place place ) )",
        3,
        -35.043,
    ),
]


@pytest.mark.parametrize(
    ("tree", "scenario", "fitness"), ISSUE_TABLE, ids=["fig1", "safe-moves", "scenario2", "scenario3"]
)
def test_issue_table_with_the_defaults(tree: str, scenario: int, fitness: float) -> None:
    result = evaluate(tree, scenario=scenario, engine="reference")
    assert result.episodes == 20
    assert result.fitness_mean == pytest.approx(fitness, abs=0.05)
    assert result.completed_fraction == 1.0
