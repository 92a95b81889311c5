"""The benchmark's table, printed and written to ``benchmarks/results.md`` with the machine."""

from __future__ import annotations

import datetime
from pathlib import Path

from evobt import __version__
from evobt.bench import machine
from evobt.bench.mujoco import mujoco_rows
from evobt.bench.python_engine import engine_table
from evobt.bench.run import ENGINES, LEVELS, Results
from evobt.bench.sections import aligned

# The authors' code on this kind of machine (issue 4): quoted, not measured by evobt.
AUTHORS_EPISODES_PER_S = (500, 1200)


def _rate(value: float) -> str:
    return f"{value:,.0f}"


def rows(results: Results) -> list[tuple[str, ...]]:
    """(measurement, deterministic, stoch3) rows; every figure is a median over repeats."""
    table: list[tuple[str, ...]] = []
    engines = results.engines
    for name in ENGINES:
        if name in results.missing:
            table.append((f"{name}: episodes/s", *("not installed" for _ in LEVELS)))
            continue
        table.append((f"{name}: episodes/s", *(_rate(engines[(name, level)].rate) for level in LEVELS)))
        if name == "fast":
            batch = results.batch
            table.append(("  the same pairs in one score_batch call", *(_rate(batch[lv].rate) for lv in LEVELS)))
    if ("fast", LEVELS[0]) in engines:
        for other in ENGINES[1:]:
            if (other, LEVELS[0]) in engines:
                ratios = (f"{engines[('fast', level)].rate / engines[(other, level)].rate:,.0f}x" for level in LEVELS)
                table.append((f"fast / {other}", *ratios))
    process = results.process
    table.append(
        (
            f"`evobt evaluate --input` process ({results.process_engine}): episodes/s",
            *(_rate(process[level].rate) for level in LEVELS),
        )
    )
    low, high = AUTHORS_EPISODES_PER_S
    table.append(
        (
            f"  the same / authors' code ({low}-{high} episodes/s, quoted)",
            *(f"{process[level].rate / high:,.0f}x-{process[level].rate / low:,.0f}x" for level in LEVELS),
        )
    )
    learning = {timing.faults: timing for timing in results.learning}
    if any(timing.skipped for timing in results.learning):
        reason = next(timing.skipped for timing in results.learning if timing.skipped)
        table.append(("generations/s of a learning run", *(reason for _ in LEVELS)))
    else:
        table.append(
            (
                f"generations/s of a learning run ({results.plan.generations} generations, "
                f"{learning[LEVELS[0]].variation} variation)",
                *(f"{learning[level].rate:,.0f} ({learning[level].seconds:.1f} s)" for level in LEVELS),
            )
        )
        table.append(("  episodes scored in that run", *(f"{learning[level].episodes:,}" for level in LEVELS)))
        table.append(
            ("  time spent in evaluation (s)", *(f"{learning[level].evaluation_seconds:.2f}" for level in LEVELS))
        )
    if results.learn_process_s:
        table.append(
            (
                f"`evobt learn` process, {results.plan.generations} generations (s)",
                *(f"{results.learn_process_s.get(level, 0.0):.1f}" for level in LEVELS),
            )
        )
    if results.default_search_s:
        table.append(
            (
                "`evobt learn --seed 1` process, default search (s)",
                *(f"{results.default_search_s.get(level, 0.0):.1f}" for level in LEVELS),
            )
        )
    table.extend(mujoco_rows(results.mujoco, results.plan.mujoco_episodes))
    if results.plan.robosuite_episodes:
        table.extend(mujoco_rows(results.robosuite, results.plan.robosuite_episodes, "robosuite"))
    return table


def text_table(results: Results) -> str:
    lines = aligned([("measurement (scenario 1)", *LEVELS), *rows(results)])
    lines.append(f"start-up of one `evobt evaluate` process: {results.startup_s * 1000:.0f} ms")
    if results.python_engine:
        lines += ["", *aligned(engine_table(results.python_engine))]
    lines += ["\n" + section.text() for section in results.sections]
    return "\n".join(lines)


def python_engine_section(results: Results) -> list[str]:
    """The engine for Python tasks before (node engine) and after (fast path), as markdown."""
    if not results.python_engine:
        return []
    table = engine_table(results.python_engine)
    first = results.python_engine[0]
    return [
        "## The engine for Python tasks",
        "",
        f"| {' | '.join(table[0])} |",
        f"|{'---|' * len(table[0])}",
        *(f"| {' | '.join(row)} |" for row in table[1:]),
        "",
        "- Episodes of a `SimulatorTask` (Python behaviors) per CPU second of the process (one core), at the "
        "task's default level: the node engine (`score_episode_on_nodes`, node objects built every episode, "
        "what every Python task ran on before), the fast path's Python loop (where its compiled loop is not "
        "built) and the fast path (`score_episode`: the tree flattened once, the compiled tick loop calling "
        f"the task's behaviors). About {first.episodes} episodes per case, the three taking turns every 50 "
        f"episodes of a tree; medians of {first.repeats} repeats. Random trees come from the GP's operators "
        "(`Operators.random_tree`) over the task's default pool, of lengths 4 to 30, each on its episodes "
        "0, 1, ...",
        "- The tutorial's cup task is the one of docs/tasks.md (`evobt.bench.cup_task`).",
        "",
    ]


def markdown(results: Results, command: str) -> str:
    plan = results.plan
    table = [("measurement (scenario 1)", *LEVELS), *rows(results)]
    lines = [
        "# evobt benchmark",
        "",
        f"`{command}` on {datetime.date.today().isoformat()}, evobt {__version__}.",
        "",
        "## Machine",
        "",
        *(f"- {key}: {value}" for key, value in machine.describe().items()),
        "",
        "## Results",
        "",
        f"| {' | '.join(table[0])} |",
        f"|{'---|' * len(table[0])}",
        *(f"| {' | '.join(row)} |" for row in table[1:]),
        "",
        f"Start-up of one `evobt evaluate` process (one tree, one episode): {results.startup_s * 1000:.0f} ms.",
        "",
        "## What was measured",
        "",
        f"- Trees: the standard set, {results.tree_count - 1} random valid trees of lengths 4 to 25 from the "
        "scenario-1 pool (structural rules of spec section 1, fixed seed) plus the Fig. 1 tree.",
        "- Episodes/s: each engine scores every tree on its own episodes "
        f"({', '.join(f'{name} {count}' for name, count in plan.episodes.items())} per tree), one call per tree "
        f"as `evobt evaluate` makes them, on one core; median of {plan.repeats} repeats, all in the same run. "
        "The score_batch row scores the same (tree, episode) pairs in a single call, as the learning loop does.",
        f"- The process row: `evobt evaluate --input FILE --episodes {results.process_episodes} --json "
        f"--engine {results.process_engine}` over the "
        f"same trees, start-up, parsing and output included; median of {plan.process_repeats} processes.",
        "- Authors' code: the paper's implementation (py_trees 0.6) was quoted at 500 to 1200 episodes/s on this "
        "kind of machine; it is not run here.",
        "- Learning: the GP loop of `evobt.gp` in-process (operators, cache, batch evaluation with the fastest "
        "engine), paper settings, scenario 1; offspring come from the compiled variation where it is built "
        "(`EVOBT_VARIATION=python` times the Python definition, same results); the `evobt learn` row, when "
        "present, is a whole process with its run folder and final evaluation. The default-search row, when "
        "present, is one whole `evobt learn --faults F --seed 1` process with every default (the racing search, "
        "its final choice and polishing included), the run the 30 s aimed at for scenario 1 is about.",
        f"- MuJoCo: whole `evobt evaluate --task mujoco --faults F --episodes {plan.mujoco_episodes} --json` "
        f"processes on the Fig. 1 tree (physics episodes, MuJoCo's import included); median of "
        f"{plan.mujoco_repeats}.",
        f"- robosuite: the same with `--task robosuite --episodes {plan.robosuite_episodes}`, once (an episode "
        "is played in robosuite's own interpreter, started by the process: its start and scene are counted).",
        "",
        *python_engine_section(results),
        *(section.markdown() for section in results.sections),
        "Measurements made apart from `evobt bench` (a version before a change against the one after it, peak "
        "memory of long runs, start-up of the command line) are in [history.md](history.md).",
        "",
    ]
    return "\n".join(lines)


def write_markdown(results: Results, command: str, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(markdown(results, command), encoding="utf-8")
