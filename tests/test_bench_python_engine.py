"""``evobt bench``'s rows for the engine of Python tasks: what is measured and how it is reported
(no timing is asserted)."""

from __future__ import annotations

import pytest

from evobt.bench import measure, python_engine, report, run
from evobt.bench.cup_task import CupTask
from evobt.genome.rules import is_valid
from evobt.genome.tokens import tree_length
from evobt.tasks.bricks import ClutteredBricksTask


@pytest.mark.parametrize("task", [ClutteredBricksTask(), CupTask()], ids=lambda task: task.name)
def test_random_trees_are_the_gps_trees_of_the_default_pool_and_fixed(task: object) -> None:
    trees = python_engine.random_trees(task, 40)
    assert trees == python_engine.random_trees(task, 40) and len(trees) == 40
    pool = task.pools[task.default_pool]
    assert all(is_valid(tree, task.vocabulary, pool.leaves) for tree in trees)
    lengths = [tree_length(tree) for tree in trees]
    assert min(lengths) >= 4 and max(lengths) <= 30 and len(set(lengths)) > 10


def test_each_case_is_measured_every_way_and_reported_with_its_speed_up() -> None:
    steps: list[str] = []
    rows = python_engine.measure_python_engine(6, 1, steps.append)
    assert [row.case for row in rows] == [
        "bricks-clutter, SOLVED_TREE", "bricks-clutter, 6 random trees",
        "tutorial's cup task, its tree", "tutorial's cup task, 6 random trees",
    ]
    assert len(steps) == 4 and [row.faults for row in rows] == ["noisy", "noisy", "slippery", "slippery"]
    for row in rows:
        assert set(row.rates) == set(python_engine.WAYS) and all(rate > 0 for rate in row.rates.values())
        assert row.speed_up == row.rates["fast path"] / row.rates["node engine"]
        assert row.episodes == 6 and row.repeats == 1
    table = python_engine.engine_table(rows)
    assert table[0][:3] == ("Python task (episodes per CPU second)", "level", "node engine")
    assert table[1][-1] == f"{rows[0].speed_up:.1f}x"

    results = run.Results(
        run.Plan.quick(),
        missing=list(run.ENGINES),
        process={level: measure.Timing(1000, 1.0, 1) for level in run.LEVELS},
        learning=[measure.LearningTiming(level, 1, skipped="not measured") for level in run.LEVELS],
        python_engine=rows,
    )
    text = report.markdown(results, "evobt bench --quick")
    assert "## The engine for Python tasks" in text
    assert "| Python task (episodes per CPU second) | level | node engine |" in text
    assert "| bricks-clutter, SOLVED_TREE | noisy |" in text
    assert "Python task (episodes per CPU second)" in report.text_table(results)


def test_without_the_compiled_loop_the_table_says_the_fast_path_is_the_python_loop(
        monkeypatch: pytest.MonkeyPatch) -> None:
    row = python_engine.EngineRow("case", "noisy", 10, 1, dict.fromkeys(python_engine.WAYS, 100.0))
    monkeypatch.setattr(python_engine, "COMPILED", False)
    assert "compiled loop not built" in python_engine.engine_table([row])[0][4]
