"""The report of an experiment: curves.csv, a figure (PNG and SVG), summary.md."""

from __future__ import annotations

import csv
import io
import math
import statistics
from dataclasses import dataclass
from pathlib import Path

from evobt.experiments.definitions import Experiment
from evobt.experiments.runs import RunOutcome, read_json
from evobt.learn.files import atomic_write_text

SAFE_MOVES = ("move_pick_s", "move_place_s")
GRID_POINTS = 400
COMPLETES = 0.5


@dataclass(frozen=True)
class RunData:
    condition: str
    index: int
    episodes: list[int]
    best: list[float]
    best_text: str
    best_length: int
    success_rate: float
    final_episodes: int

    def best_at(self, episodes: float) -> float:
        """Best fitness after ``episodes`` episodes (the run's last value past its end)."""
        value = self.best[0]
        for count, best in zip(self.episodes, self.best, strict=True):
            if count > episodes:
                break
            value = best
        return value

    @property
    def uses_safe_moves(self) -> bool:
        return any(move in self.best_text.split() for move in SAFE_MOVES)

    @property
    def completes(self) -> bool:
        """The best tree completes the task in more than half of its fresh episodes."""
        return self.success_rate > COMPLETES

    def episodes_to(self, threshold: float) -> int | None:
        for count, best in zip(self.episodes, self.best, strict=True):
            if best >= threshold:
                return count
        return None


def load_run(outcome: RunOutcome) -> RunData:
    folder = Path(outcome.folder)
    episodes, best = [], []
    with open(folder / "log.csv", newline="", encoding="utf-8") as handle:
        for row in csv.DictReader(handle):
            episodes.append(int(row["episodes"]))
            best.append(float(row["best_fitness"]))
    best_json = read_json(folder / "best.json")
    final = read_json(folder / "final.json")
    length = sum(1 for token in best_json["tokens"] if token != ")")
    return RunData(
        outcome.condition,
        outcome.index,
        episodes,
        best,
        best_json["text"],
        length,
        final["success_rate"],
        final["episodes"],
    )


def _mean_std(values: list[float]) -> tuple[float, float]:
    return statistics.fmean(values), (statistics.pstdev(values) if len(values) > 1 else 0.0)


def write_curves_csv(path: Path, runs: list[RunData]) -> None:
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["condition", "run", "episodes", "best_fitness"])
    for run in runs:
        for count, best in zip(run.episodes, run.best, strict=True):
            writer.writerow([run.condition, run.index, count, repr(best)])
    atomic_write_text(path, out.getvalue())


def write_figure(folder: Path, experiment: Experiment, by_condition: dict[str, list[RunData]]) -> None:
    """Mean best fitness against episodes per condition, with a ±1 standard deviation band
    (kept within the best and worst run, since a run can not beat its own best)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 4.5), dpi=110)
    lowest = 0.0
    highest = 10.0
    for condition in experiment.conditions:
        runs = by_condition.get(condition.name, [])
        if not runs:
            continue
        end = max(run.episodes[-1] for run in runs)
        grid = [end * k / GRID_POINTS for k in range(GRID_POINTS + 1)]
        means, lows, highs = [], [], []
        for x in grid:
            values = [run.best_at(x) for run in runs]
            mean, std = _mean_std(values)
            means.append(mean)
            lows.append(max(mean - std, min(values)))
            highs.append(min(mean + std, max(values)))
        (line,) = axes.plot(grid, means, label=f"{condition.label} ({len(runs)} runs)")
        axes.fill_between(grid, lows, highs, color=line.get_color(), alpha=0.15, linewidth=0)
        lowest = min(lowest, min(means[len(means) // 20 :]))
        highest = max(highest, max(highs) + abs(max(highs)) * 0.05)
    axes.set_xlabel("episodes")
    axes.set_ylabel("best fitness (mean of runs)")
    axes.set_title(experiment.title)
    axes.set_ylim(bottom=max(lowest * 1.1, -4000.0), top=highest)
    axes.grid(alpha=0.3)
    axes.legend(loc="lower right")
    figure.tight_layout()
    for suffix in ("png", "svg"):
        temporary = folder / f".curves.tmp.{suffix}"
        figure.savefig(temporary)
        temporary.replace(folder / f"curves.{suffix}")
    plt.close(figure)


def _format(value: float | None, digits: int = 2) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:.{digits}f}"


def threshold_note(experiment: Experiment, by_condition: dict[str, list[RunData]]) -> str:
    """What the summary table's threshold and success columns mean."""
    episodes = sorted({run.final_episodes for runs in by_condition.values() for run in runs})
    if experiment.threshold is None:
        threshold = "No threshold for 'episodes to threshold' (the task sets no fitness_threshold). "
    else:
        threshold = f"Threshold for 'episodes to threshold': best fitness >= {experiment.threshold:g}. "
    return threshold + (
        f"Success rate: the best tree of each run re-scored on {', '.join(map(str, episodes)) or 'no'} "
        "fresh episodes at its level."
    )


def summary_table(experiment: Experiment, runs_asked: int, by_condition: dict[str, list[RunData]]) -> list[str]:
    """The summary's table, one row per condition (also copied into the paper's report)."""
    header = "| condition | runs | final best fitness (mean ± sd) | median episodes to threshold | reached | "
    header += "success rate of best trees (mean, min) | best-tree length (median) |"
    rule = "|---|---|---|---|---|---|---|"
    if experiment.name == "safety":
        header += " use safe moves |"
        rule += "---|"
    lines = [header, rule]
    for condition in experiment.conditions:
        runs = by_condition.get(condition.name, [])
        if not runs:
            lines.append(f"| {condition.label} | 0/{runs_asked} | - | - | - | - | - |")
            continue
        mean, std = _mean_std([run.best[-1] for run in runs])
        reached = []
        if experiment.threshold is not None:
            reached = [count for run in runs if (count := run.episodes_to(experiment.threshold)) is not None]
        median_episodes = statistics.median(reached) if reached else None
        success = [run.success_rate for run in runs]
        length = statistics.median(run.best_length for run in runs)
        reached_text = "-" if experiment.threshold is None else f"{len(reached)}/{len(runs)}"
        row = (
            f"| {condition.label} | {len(runs)}/{runs_asked} | {mean:.2f} ± {std:.2f} | "
            f"{_format(median_episodes, 0)} | {reached_text} | "
            f"{statistics.fmean(success):.3f}, {min(success):.3f} | {length:g} |"
        )
        if experiment.name == "safety":
            row += f" {sum(run.uses_safe_moves for run in runs)}/{len(runs)} |"
        lines.append(row)
    return lines


def summary_markdown(experiment: Experiment, runs_asked: int, by_condition: dict[str, list[RunData]]) -> str:
    lines = [
        f"# {experiment.title}",
        "",
        threshold_note(experiment, by_condition),
        "",
        *summary_table(experiment, runs_asked, by_condition),
        "",
        "## Best trees",
        "",
    ]
    for condition in experiment.conditions:
        for run in by_condition.get(condition.name, []):
            lines.append(
                f"- {condition.label}, run {run.index}: fitness {run.best[-1]:.2f}, "
                f"success {run.success_rate:.3f}: `{run.best_text}`"
            )
    return "\n".join(lines) + "\n"


def write_report(
    experiment: Experiment, folder: Path, runs_asked: int, outcomes: list[RunOutcome]
) -> dict[str, list[RunData]]:
    """curves.csv, the figure and summary.md; the runs' data by condition, for the paper's report."""
    runs = [load_run(outcome) for outcome in outcomes]
    by_condition: dict[str, list[RunData]] = {}
    for run in runs:
        by_condition.setdefault(run.condition, []).append(run)
    write_curves_csv(folder / "curves.csv", runs)
    if runs:
        write_figure(folder, experiment, by_condition)
    atomic_write_text(folder / "summary.md", summary_markdown(experiment, runs_asked, by_condition))
    return by_condition
