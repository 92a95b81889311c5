"""``evobt bench``: the standard tree set and the results file (no timing is asserted)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from evobt.bench.trees import FIG1, MAX_LENGTH, MIN_LENGTH, standard_trees
from evobt.cli import main
from evobt.genome.forms import read_tree
from evobt.genome.rules import is_valid
from evobt.genome.tokens import tree_length
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.pools import pool


def test_standard_set_is_fixed_valid_and_ends_with_fig1() -> None:
    trees = standard_trees(300)
    assert trees == standard_trees(300)
    assert len(trees) == 301
    assert trees[-1] == read_tree(FIG1, VOCABULARY)
    leaves = pool("scenario1").leaves
    assert all(is_valid(tree, VOCABULARY, leaves) for tree in trees)
    lengths = {tree_length(tree) for tree in trees[:-1]}
    assert min(lengths) == MIN_LENGTH and max(lengths) == MAX_LENGTH
    assert len(set(trees)) > 290


def test_quick_bench_prints_the_table_and_writes_the_results_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    output = tmp_path / "benchmarks" / "results.md"
    assert main(["bench", "--quick", "--trees", "8", "--generations", "3", "--engine-episodes", "20",
                 "--output", str(output)]) == 0
    printed = capsys.readouterr().out
    assert "reference: episodes/s" in printed and "`evobt evaluate --input` process" in printed
    text = output.read_text(encoding="utf-8")
    assert "`evobt bench --quick --trees 8 --generations 3 --engine-episodes 20`" in text
    for key in ("- CPU: ", "- cores: ", "- Python: "):
        assert key in text
    assert "| measurement (scenario 1) | deterministic | stoch3 |" in text
    assert "generations/s of a learning run" in text
    assert "8 random valid trees" in text
    fitted = text[text.index("## A fitted model's episodes"):]
    assert "| compiled loop |" in fitted and "| Python behaviors |" in fitted and "1.0x" in fitted
    stones = text[text.index("## Stepping stones' watched episodes"):]
    assert "| watched: a look after each act |" in stones and "| watched: every action wrapped |" in stones
    mujoco_row = next(line for line in text.splitlines() if line.startswith("| `evobt evaluate --task mujoco` process"))
    assert "Fig. 1, 1 episodes" in mujoco_row
    if importlib.util.find_spec("mujoco") is not None:
        rates = [float(cell.split()[0]) for cell in mujoco_row.strip("| ").split(" | ")[1:]]
        assert len(rates) == 2 and all(rate > 0 for rate in rates)


def test_the_full_plan_times_the_default_search_and_reports_it(monkeypatch: pytest.MonkeyPatch) -> None:
    from evobt.bench import measure, report, run

    assert run.Plan().default_search and not run.Plan.quick().default_search
    asked: list[list[str]] = []
    monkeypatch.setattr(measure, "_learn_seconds", lambda options: asked.append(options) or 21.5)
    assert measure.default_search_seconds("stoch3", "auto") == 21.5
    assert asked == [["--faults", "stoch3", "--seed", "1", "--engine", "auto"]]  # every other setting the default
    results = run.Results(
        run.Plan(),
        missing=list(run.ENGINES),
        process={level: measure.Timing(1000, 1.0, 1) for level in run.LEVELS},
        learning=[measure.LearningTiming(level, 1, skipped="not measured") for level in run.LEVELS],
        default_search_s={"deterministic": 20.25, "stoch3": 23.5},
    )
    assert ("`evobt learn --seed 1` process, default search (s)", "20.2", "23.5") in report.rows(results)


def test_two_runs_at_once_score_twice_one_run_s_episodes_and_end_with_its_tree() -> None:
    from evobt.bench.workers import TASKS, side_by_side, timed_run

    task, faults, _ = TASKS[1]
    alone = timed_run(task, faults, 3000, {"workers": 1})
    both = side_by_side(task, faults, 3000)
    assert alone is not None and both.episodes == 2 * alone.episodes and both.tree == alone.tree
