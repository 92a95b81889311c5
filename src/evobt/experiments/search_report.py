"""The report of an experiment that compares searches: summary.md, search.csv and figures.

For every target condition and search it gives the success rate and mean fitness of the
runs' best trees on their 1000 fresh episodes (``final.json``), set against the expert's
tree on the very same episodes, with wall time and episodes used. The figures follow the
best tree of each run through its ``history.tsv``: each tree is re-scored on
:data:`CURVE_EPISODES` fresh episodes, and the median over runs of its success rate is
drawn against episodes and against wall time.
"""

from __future__ import annotations

import csv
import io
import math
import statistics
from dataclasses import dataclass
from pathlib import Path

from evobt.evaluate.scoring import make_task_scorer
from evobt.experiments.definitions import COMPARED_PRESETS, TARGETS, Experiment, Target
from evobt.experiments.runs import RunOutcome, read_json
from evobt.gp.config import load_config_file, make_config
from evobt.learn.files import atomic_write_text

CURVE_EPISODES = 200
CURVE_POINTS = 40
"""History points re-scored per run (log-spaced in episodes, the last always kept)."""
SUCCESS_SLACK = 0.01
FITNESS_SLACK = 0.02
"""A run matches the expert when its success rate is no lower by more than 0.01 and its
mean fitness no lower by more than 2 % (on the same fresh episodes)."""


@dataclass(frozen=True)
class SearchRun:
    target: str
    preset: str
    seed: int
    success: float
    fitness: float
    expert_success: float
    expert_fitness: float
    wall_s: float
    episodes: int
    curve: list[tuple[int, float, float]]
    """(episodes, wall seconds, success rate of the best tree then)."""
    tree: str

    @property
    def matches_expert(self) -> bool:
        return (
            self.success >= self.expert_success - SUCCESS_SLACK
            and self.fitness >= self.expert_fitness - FITNESS_SLACK * abs(self.expert_fitness)
        )


def _history(folder: Path) -> list[tuple[int, float, tuple[str, ...]]]:
    """(episodes, wall seconds, best tree) at each change of the best tree."""
    wall: dict[int, float] = {}
    with open(folder / "log.csv", newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            wall[int(row["generation"])] = float(row["wall_s"])
    points = []
    for line in (folder / "history.tsv").read_text(encoding="utf-8").splitlines()[1:]:
        generation, episodes, text = line.split("\t")
        points.append((int(episodes), wall.get(int(generation), 0.0), tuple(text.split())))
    return points


def _thin(points: list[tuple[int, float, tuple[str, ...]]]) -> list[tuple[int, float, tuple[str, ...]]]:
    """At most CURVE_POINTS points, log-spaced in episodes, the last one kept."""
    if len(points) <= CURVE_POINTS:
        return points
    kept, next_mark = [], 0.0
    top = math.log(max(points[-1][0], 2))
    for point in points[:-1]:
        if math.log(max(point[0], 1)) >= next_mark:
            kept.append(point)
            next_mark = math.log(max(point[0], 1)) + top / CURVE_POINTS
    return [*kept, points[-1]]


def load_search_run(outcome: RunOutcome, target: Target, preset: str) -> SearchRun:
    folder = Path(outcome.folder)
    final = read_json(folder / "final.json")
    meta = read_json(folder / "meta.json")
    config = make_config(load_config_file(folder / "config.toml"))
    task = config.load_task()
    seed = int(final["episode_seed"])
    scorer = make_task_scorer(task, config.faults, seed)
    count = int(final["episodes"])
    values, completed = scorer([tuple(target.expert.split())] * count, range(count))
    curve = []
    for episodes, wall_s, tree in _thin(_history(folder)):
        _, done = scorer([tree] * CURVE_EPISODES, range(CURVE_EPISODES))
        curve.append((episodes, wall_s, sum(done) / CURVE_EPISODES))
    total = int(meta.get("episodes", curve[-1][0] if curve else 0))
    curve.append((total, float(meta.get("wall_s", 0.0)), float(final["success_rate"])))
    return SearchRun(
        target.name, preset, config.seed, float(final["success_rate"]), float(final["fitness_mean"]),
        sum(completed) / count, math.fsum(values) / count, float(meta.get("wall_s", 0.0)), total, curve,
        str(final["text"]),
    )


def _median_curve(runs: list[SearchRun], axis: int, grid: list[float]) -> list[float]:
    """The median over runs of each run's success rate at each grid value (0 before its first point)."""
    values = []
    for x in grid:
        at = []
        for run in runs:
            rate = 0.0
            for point in run.curve:
                if point[axis] > x:
                    break
                rate = point[2]
            at.append(rate)
        values.append(statistics.median(at))
    return values


def write_figures(folder: Path, by_key: dict[tuple[str, str], list[SearchRun]]) -> None:
    """Two figures, one panel per target: median success rate against episodes, and against wall time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    for axis, name, label in ((0, "search-episodes", "episodes"), (1, "search-time", "wall time (s)")):
        figure = Figure(figsize=(13, 6.5), dpi=100)
        FigureCanvasAgg(figure)
        panels = figure.subplots(2, 4)
        for panel, target in zip(panels.flat, TARGETS, strict=False):
            for preset in COMPARED_PRESETS:
                runs = by_key.get((target.name, preset), [])
                if not runs:
                    continue
                end = max(run.curve[-1][axis] for run in runs)
                start = max(1.0, min(run.curve[0][axis] for run in runs)) if axis == 0 else 0.0
                if axis == 0:
                    grid = [start * (end / start) ** (k / 200) for k in range(201)]
                else:
                    grid = [end * k / 200 for k in range(201)]
                panel.plot(grid, _median_curve(runs, axis, grid), label=f"{preset} ({len(runs)} runs)")
            expert = [
                run.expert_success for preset in COMPARED_PRESETS for run in by_key.get((target.name, preset), [])
            ]
            if expert:
                panel.axhline(statistics.fmean(expert), color="grey", linestyle="--", linewidth=1, label="expert tree")
            if axis == 0:
                panel.set_xscale("log")
            panel.set_ylim(-0.02, 1.02)
            panel.set_title(target.label, fontsize=10)
            panel.grid(alpha=0.3)
        last = panels.flat[-1]
        handles, labels = panels.flat[0].get_legend_handles_labels()
        last.axis("off")
        last.legend(handles, labels, loc="center")
        figure.supxlabel(label)
        figure.supylabel("success rate of the best tree (median of runs)")
        figure.tight_layout()
        for suffix in ("png", "svg"):
            temporary = folder / f".{name}.tmp.{suffix}"
            figure.savefig(temporary)
            temporary.replace(folder / f"{name}.{suffix}")


def _range(values: list[float], digits: int, worst_is_low: bool = True) -> str:
    worst = min(values) if worst_is_low else max(values)
    return f"{statistics.median(values):.{digits}f} ({worst:.{digits}f})"


def summary_markdown(
    experiment: Experiment, runs_asked: int, by_key: dict[tuple[str, str], list[SearchRun]]
) -> tuple[str, str]:
    """summary.md and search.csv (one row per run)."""
    lines = [
        f"# {experiment.title}",
        "",
        "Each run's best tree and the expert's tree on the same 1000 fresh episodes (final.json's). "
        "Medians, with the worst run in brackets. A run matches the expert when its success rate is no lower by "
        "more than 0.01 and its mean fitness no lower by more than 2 %.",
        "",
        "| condition | expert success, fitness | search | runs | success rate | mean fitness | matches expert "
        "| wall s | episodes |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    rows = io.StringIO()
    writer = csv.writer(rows, lineterminator="\n")
    writer.writerow(["target", "preset", "seed", "success", "fitness", "expert_success", "expert_fitness",
                     "matches_expert", "wall_s", "episodes", "tree"])
    for target in TARGETS:
        for preset in COMPARED_PRESETS:
            runs = by_key.get((target.name, preset), [])
            if not runs:
                lines.append(f"| {target.label} | - | {preset} | 0/{runs_asked} | - | - | - | - | - |")
                continue
            expert = (
                statistics.fmean(r.expert_success for r in runs), statistics.fmean(r.expert_fitness for r in runs)
            )
            matched = sum(run.matches_expert for run in runs)
            lines.append(
                f"| {target.label} | {expert[0]:.3f}, {expert[1]:.2f} | {preset} | {len(runs)}/{runs_asked} | "
                f"{_range([r.success for r in runs], 3)} | {_range([r.fitness for r in runs], 2)} | "
                f"{matched}/{len(runs)} | {_range([r.wall_s for r in runs], 1, worst_is_low=False)} | "
                f"{statistics.median(r.episodes for r in runs):,.0f} |"
            )
            for run in runs:
                writer.writerow([run.target, run.preset, run.seed, run.success, run.fitness, run.expert_success,
                                 run.expert_fitness, run.matches_expert, run.wall_s, run.episodes, run.tree])
    lines += ["", "## Best trees", ""]
    for target in TARGETS:
        for preset in COMPARED_PRESETS:
            for run in by_key.get((target.name, preset), []):
                lines.append(
                    f"- {target.label}, {preset}, seed {run.seed}: success {run.success:.3f}, "
                    f"fitness {run.fitness:.2f}: `{run.tree}`"
                )
    return "\n".join(lines) + "\n", rows.getvalue()


def write_search_report(experiment: Experiment, folder: Path, runs_asked: int, outcomes: list[RunOutcome]) -> None:
    conditions = {
        f"{preset}-{target.name}": (target, preset) for target in TARGETS for preset in COMPARED_PRESETS
    }
    by_key: dict[tuple[str, str], list[SearchRun]] = {}
    for outcome in outcomes:
        target, preset = conditions[outcome.condition]
        by_key.setdefault((target.name, preset), []).append(load_search_run(outcome, target, preset))
    summary, table = summary_markdown(experiment, runs_asked, by_key)
    atomic_write_text(folder / "search.csv", table)
    if by_key:
        write_figures(folder, by_key)
    atomic_write_text(folder / "summary.md", summary)
