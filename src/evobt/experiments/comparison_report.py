"""The report of an experiment that compares methods: summary.md, NAME.csv and figures.

For every target and method it gives the success rate and mean fitness of the runs'
best trees on their 1000 fresh episodes (``final.json``), set against the expert's tree
on the very same episodes, with wall time and episodes used, and the episodes and time
a run took to first match the expert. The figures follow the best tree of each run
through its ``history.tsv``: each tree is re-scored on :data:`CURVE_EPISODES` fresh
episodes, and the median over runs of its success rate is drawn against episodes and
against wall time. A comparison that ``plans`` also scores the planner's tree alone on
each run's episodes (the plan the ``plans_from`` method starts from; its time is the
planner's, its episodes those it simulated, repair included).
"""

from __future__ import annotations

import csv
import io
import math
import statistics
import time
from dataclasses import dataclass
from pathlib import Path

from evobt.evaluate.scoring import make_task_scorer
from evobt.experiments.definitions import Comparison, Experiment, Target
from evobt.experiments.detailed import DetailedPlayer, InDetail
from evobt.experiments.runs import RunOutcome, read_json
from evobt.experiments.tidiness import Tidiness, tidiness
from evobt.gp.cache import BatchScorer
from evobt.gp.config import load_config_file, make_config
from evobt.gp.structure import StructureChecker
from evobt.learn.files import atomic_write_text
from evobt.stats import mean_and_margin
from evobt.tasks.base import noise_free

CURVE_EPISODES = 200
CURVE_POINTS = 40
"""History points re-scored per run (log-spaced in episodes, the last always kept)."""
SUCCESS_SLACK = 0.01
FITNESS_SLACK = 0.02
"""A run matches the expert when its success rate is no lower by more than 0.01 and its
mean fitness no lower by more than 2 % (on the same fresh episodes)."""


PLANNER = "planner"
"""The method name of the planner's tree alone."""


@dataclass(frozen=True)
class SearchRun:
    target: str
    method: str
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
    found_s: float = 0.0
    """Wall seconds when the run's best tree was first as good as its final one (:func:`found_at`)."""
    detailed: InDetail | None = None
    """The best tree in the comparison's detailed simulator, when it names one."""
    confirm_s: float = 0.0
    """Wall seconds the run spent confirming its tree in a detailed simulator (``--confirm``)."""
    tidiness: Tidiness | None = None
    """Whether the best tree still carries what a reader would strike out, when the comparison asks."""

    @property
    def wall_to_found(self) -> float:
        """How much longer the run took than it needed to hold its final tree (or one as good)."""
        return self.wall_s / self.found_s if self.found_s > 0 else 1.0

    @property
    def matches_expert(self) -> bool:
        return (
            self.success >= self.expert_success - SUCCESS_SLACK
            and self.fitness >= self.expert_fitness - FITNESS_SLACK * abs(self.expert_fitness)
        )

    def first_at_expert(self) -> tuple[int, float] | None:
        """Episodes and wall seconds when the best tree first reached the expert's success rate."""
        for episodes, wall_s, success in self.curve:
            if success >= self.expert_success - SUCCESS_SLACK:
                return episodes, wall_s
        return None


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


def found_at(folder: Path, scorer: BatchScorer, count: int, final: tuple[str, ...]) -> float:
    """Wall seconds when the best tree of the run first was as good as its final tree: its
    mean on the run's ``count`` fresh episodes no lower than the final tree's by more than
    two standard errors of the paired differences. When no tree of the evolution was (the
    final choice made it), the end of the evolution."""
    final_values, _ = scorer([final] * count, range(count))
    for _, wall_s, tree in _history(folder):
        values, _ = scorer([tree] * count, range(count))
        mean, margin = mean_and_margin([a - b for a, b in zip(values, final_values, strict=True)])
        if mean >= -margin:
            return wall_s
    with open(folder / "log.csv", newline="", encoding="utf-8") as handle:
        return max((float(row["wall_s"]) for row in csv.DictReader(handle)), default=0.0)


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


def load_search_run(
    outcome: RunOutcome,
    target: Target,
    method: str,
    plan: bool = False,
    player: DetailedPlayer | None = None,
    tidy_episodes: int = 0,
) -> list[SearchRun]:
    """The run, and with ``plan`` the planner's tree alone scored on the run's episodes;
    with ``player``, the best tree in its detailed simulator too."""
    folder = Path(outcome.folder)
    final = read_json(folder / "final.json")
    meta = read_json(folder / "meta.json")
    config = make_config(load_config_file(folder / "config.toml"))
    task = config.load_task()
    seed = int(final["episode_seed"])
    scorer = make_task_scorer(task, config.faults, seed)
    count = int(final["episodes"])

    def fresh(tree: tuple[str, ...]) -> tuple[float, float]:
        values, completed = scorer([tree] * count, range(count))
        return sum(completed) / count, math.fsum(values) / count

    expert_success, expert_fitness = fresh(tuple(target.expert.split()))
    curve = []
    for episodes, wall_s, tree in _thin(_history(folder)):
        _, done = scorer([tree] * CURVE_EPISODES, range(CURVE_EPISODES))
        curve.append((episodes, wall_s, sum(done) / CURVE_EPISODES))
    total = int(meta.get("episodes", curve[-1][0] if curve else 0))
    curve.append((total, float(meta.get("wall_s", 0.0)), float(final["success_rate"])))
    best = tuple(str(final["text"]).split())
    found_s = found_at(folder, scorer, count, best)
    detailed = player.check(config, best, seed, count, folder) if player is not None else None
    tidy = None
    if tidy_episodes:
        vocabulary = task.pools[config.pool].vocabulary
        tidy = tidiness(best, make_task_scorer(task, config.faults, seed), StructureChecker(vocabulary.conditions,
                        vocabulary.actions), 1 if noise_free(task, config.faults) else tidy_episodes)
    runs = [SearchRun(
        target.name, method, config.seed, float(final["success_rate"]), float(final["fitness_mean"]),
        expert_success, expert_fitness, float(meta.get("wall_s", 0.0)), total, curve, str(final["text"]), found_s,
        detailed, float(meta.get("confirm_in_s", 0.0)), tidy,
    )]
    if plan:
        from evobt.plan import make_plan

        started = time.perf_counter()
        planned = make_plan(task, faults=config.faults, pool=config.pool, alternatives=config.plan_alternatives,
                            repair=config.plan_repair, seed=config.seed)
        wall_s = time.perf_counter() - started
        success, fitness = fresh(planned.tree)
        episodes = planned.expansions + 2 + (planned.repair.played if planned.repair is not None else 0)
        runs.append(SearchRun(target.name, PLANNER, config.seed, success, fitness, expert_success, expert_fitness,
                              wall_s, episodes, [(episodes, wall_s, success)], planned.text))
    return runs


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


def _methods(comparison: Comparison) -> list[str]:
    return [method.name for method in comparison.methods] + ([PLANNER] if comparison.plans else [])


def _labels(comparison: Comparison) -> dict[str, str]:
    return {**{method.name: method.label for method in comparison.methods}, PLANNER: "planner alone"}


def write_figures(folder: Path, name: str, comparison: Comparison,
                  by_key: dict[tuple[str, str], list[SearchRun]]) -> None:
    """Two figures, one panel per target: median success rate against episodes, and against wall time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    methods, labels = _methods(comparison), _labels(comparison)
    panels_wanted = len(comparison.targets) + 1  # the last one holds the legend
    columns = panels_wanted if panels_wanted <= 5 else 4
    rows = math.ceil((len(comparison.targets) + 1) / columns)
    for axis, figure_name, label in ((0, f"{name}-episodes", "episodes"), (1, f"{name}-time", "wall time (s)")):
        figure = Figure(figsize=(3.25 * columns, 3.25 * rows + 1.0), dpi=100)
        FigureCanvasAgg(figure)
        panels = figure.subplots(rows, columns, squeeze=False)
        for panel, target in zip(panels.flat, comparison.targets, strict=False):
            for preset in methods:
                runs = by_key.get((target.name, preset), [])
                if not runs:
                    continue
                if preset == PLANNER:  # one tree, made at once: a point, not a curve
                    x = statistics.median(run.curve[0][axis] for run in runs)
                    panel.plot([max(x, 1.0) if axis == 0 else x], [statistics.median(run.success for run in runs)],
                               marker="o", linestyle="none", label=f"{labels[preset]} ({len(runs)} runs)")
                    continue
                end = max(run.curve[-1][axis] for run in runs)
                start = max(1.0, min(run.curve[0][axis] for run in runs)) if axis == 0 else 0.0
                if axis == 0:
                    grid = [start * (end / start) ** (k / 200) for k in range(201)]
                else:
                    grid = [end * k / 200 for k in range(201)]
                panel.plot(grid, _median_curve(runs, axis, grid), label=f"{labels[preset]} ({len(runs)} runs)")
            expert = [run.expert_success for preset in methods for run in by_key.get((target.name, preset), [])]
            if expert:
                panel.axhline(statistics.fmean(expert), color="grey", linestyle="--", linewidth=1, label="expert tree")
            if axis == 0:
                panel.set_xscale("log")
            panel.set_ylim(-0.02, 1.02)
            panel.set_title(target.label, fontsize=10)
            panel.grid(alpha=0.3)
        last = panels.flat[-1]
        handles, legend_labels = panels.flat[0].get_legend_handles_labels()
        last.axis("off")
        last.legend(handles, legend_labels, loc="center")
        figure.supxlabel(label)
        figure.supylabel("success rate of the best tree (median of runs)")
        figure.tight_layout()
        for unused in list(panels.flat)[len(comparison.targets):-1]:
            unused.axis("off")
        for suffix in ("png", "svg"):
            temporary = folder / f".{figure_name}.tmp.{suffix}"
            figure.savefig(temporary)
            temporary.replace(folder / f"{figure_name}.{suffix}")


def _range(values: list[float], digits: int, worst_is_low: bool = True) -> str:
    worst = min(values) if worst_is_low else max(values)
    return f"{statistics.median(values):.{digits}f} ({worst:.{digits}f})"


def _to_expert(runs: list[SearchRun]) -> str:
    """How many runs reached the expert's success rate, and their median episodes and time to it."""
    reached = [point for point in (run.first_at_expert() for run in runs) if point is not None]
    if not reached:
        return f"0/{len(runs)} | - | -"
    return (f"{len(reached)}/{len(runs)} | {statistics.median(p[0] for p in reached):,.0f} | "
            f"{statistics.median(p[1] for p in reached):.1f}")


def summary_markdown(
    experiment: Experiment, runs_asked: int, by_key: dict[tuple[str, str], list[SearchRun]]
) -> tuple[str, str]:
    """summary.md and the table of runs (one CSV row per run)."""
    comparison = experiment.comparison
    assert comparison is not None
    labels = _labels(comparison)
    lines = [
        f"# {experiment.title}",
        "",
        "Each run's best tree and the expert's tree on the same 1000 fresh episodes (final.json's). "
        "Medians, with the worst run in brackets. A run matches the expert when its success rate is no lower by "
        "more than 0.01 and its mean fitness no lower by more than 2 %. 'At expert': the runs whose best tree "
        "reached the expert's success rate (less 0.01; on 200 fresh episodes while learning), with the median "
        "episodes and wall seconds it took them. 'Wall / found': the run's wall time over the time at which its "
        "best tree was first as good as its final tree (no lower on the same fresh episodes by more than two "
        "standard errors of the paired differences; the end of evolution when only the final choice made it).",
        "",
        "| condition | expert success, fitness | method | runs | success rate | mean fitness | matches expert "
        "| wall s | episodes | at expert | episodes to it | s to it | wall / found |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    rows = io.StringIO()
    writer = csv.writer(rows, lineterminator="\n")
    writer.writerow(["target", "method", "seed", "success", "fitness", "expert_success", "expert_fitness",
                     "matches_expert", "wall_s", "episodes", "found_s", "holds_in_detail", "tree"])
    for target in comparison.targets:
        for method in _methods(comparison):
            runs = by_key.get((target.name, method), [])
            if not runs:
                lines.append(f"| {target.label} | - | {labels[method]} | 0/{runs_asked} |" + " - |" * 9)
                continue
            expert = (
                statistics.fmean(r.expert_success for r in runs), statistics.fmean(r.expert_fitness for r in runs)
            )
            matched = sum(run.matches_expert for run in runs)
            lines.append(
                f"| {target.label} | {expert[0]:.3f}, {expert[1]:.2f} | {labels[method]} | {len(runs)}/{runs_asked} | "
                f"{_range([r.success for r in runs], 3)} | {_range([r.fitness for r in runs], 2)} | "
                f"{matched}/{len(runs)} | {_range([r.wall_s for r in runs], 1, worst_is_low=False)} | "
                f"{statistics.median(r.episodes for r in runs):,.0f} | {_to_expert(runs)} | "
                f"{_range([r.wall_to_found for r in runs], 1, worst_is_low=False)} |"
            )
            for run in runs:
                writer.writerow([run.target, run.method, run.seed, run.success, run.fitness, run.expert_success,
                                 run.expert_fitness, run.matches_expert, run.wall_s, run.episodes, run.found_s,
                                 "" if run.detailed is None else run.detailed.holds, run.tree])
    if comparison.detailed:
        lines += _detailed_section(comparison, labels, by_key)
    if comparison.tidiness:
        lines += _tidiness_section(comparison, labels, by_key)
    lines += ["", "## Best trees", ""]
    for target in comparison.targets:
        for method in _methods(comparison):
            for run in by_key.get((target.name, method), []):
                where = "" if run.detailed is None else ", " + _in_detail(comparison.detailed, run.detailed)
                lines.append(
                    f"- {target.label}, {labels[method]}, seed {run.seed}: success {run.success:.3f}, "
                    f"fitness {run.fitness:.2f}{where}: `{run.tree}`"
                )
    return "\n".join(lines) + "\n", rows.getvalue()


def _in_detail(name: str, detailed: InDetail) -> str:
    rates = "; ".join(
        f"{level} {machine:.3f} in the state machine, {rate:.3f} in {name}"
        for level, (machine, rate, _) in detailed.levels.items()
    )
    return f"{rates} ({'holds' if detailed.holds else 'does not hold'})"


def _detailed_section(
    comparison: Comparison, labels: dict[str, str], by_key: dict[tuple[str, str], list[SearchRun]]
) -> list[str]:
    """Each method's best trees in the detailed simulator: how many hold, and their success rates."""
    name, episodes = comparison.detailed, comparison.detailed_episodes
    lines = [
        "", f"## In {name}", "",
        f"Each run's best tree on {episodes} fresh episodes in {name} at each level checked (without faults, and at "
        "the run's level), against its success rate in the state machine on the run's 1000 fresh episodes at the "
        f"same level. It holds when at every level it does no worse in {name} by more than 0.1. Medians, with the "
        "worst run in brackets.", "",
        f"'s confirming': the wall seconds a run spent confirming its tree in {name} (--confirm), median (most).",
        "",
        f"| condition | method | hold in {name} | level | state machine | {name} | s confirming |",
        "|---|---|---|---|---|---|---|",
    ]
    for target in comparison.targets:
        for method in _methods(comparison):
            runs = [run for run in by_key.get((target.name, method), []) if run.detailed is not None]
            if not runs:
                continue
            held = sum(run.detailed.holds for run in runs if run.detailed is not None)
            for level in runs[0].detailed.levels if runs[0].detailed is not None else ():
                machine = [run.detailed.levels[level][0] for run in runs if run.detailed is not None]
                detailed = [run.detailed.levels[level][1] for run in runs if run.detailed is not None]
                confirming = _range([run.confirm_s for run in runs], 1, worst_is_low=False)
                lines.append(
                    f"| {target.label} | {labels[method]} | {held}/{len(runs)} | {level} | "
                    f"{_range(machine, 3)} | {_range(detailed, 3)} | {confirming} |"
                )
    return lines


def _tidiness_section(
    comparison: Comparison, labels: dict[str, str], by_key: dict[tuple[str, str], list[SearchRun]]
) -> list[str]:
    """How many best trees of each method still carry what a reader would strike out."""
    lines = [
        "", "## Tidiness", "",
        f"Each run's best tree: does a control node have one child, and does an edit that only takes away (a leaf "
        f"removed, a one-child node replaced by its child) gain beyond two standard errors of the paired "
        f"differences on {comparison.tidiness} common fresh episodes (one where nothing fails)?", "",
        "| method | trees | with a one-child node | with a take-away that gains | tidy |",
        "|---|---|---|---|---|",
    ]
    for method in _methods(comparison):
        runs = [run for target in comparison.targets for run in by_key.get((target.name, method), [])
                if run.tidiness is not None]
        if runs:
            one = sum(run.tidiness.one_child_nodes > 0 for run in runs if run.tidiness is not None)
            gains = sum(run.tidiness.gaining_take_aways > 0 for run in runs if run.tidiness is not None)
            tidy = sum(run.tidiness.tidy for run in runs if run.tidiness is not None)
            lines.append(f"| {labels[method]} | {len(runs)} | {one} | {gains} | {tidy} |")
    return lines


def write_comparison_report(experiment: Experiment, folder: Path, runs_asked: int,
                            outcomes: list[RunOutcome]) -> None:
    comparison = experiment.comparison
    assert comparison is not None
    conditions = {
        f"{method.name}-{target.name}": (target, method.name)
        for target in comparison.targets for method in comparison.methods
    }
    planner_from = comparison.plans_from or comparison.methods[0].name
    by_key: dict[tuple[str, str], list[SearchRun]] = {}
    player = DetailedPlayer(comparison.detailed, comparison.detailed_episodes) if comparison.detailed else None
    try:
        for outcome in sorted(outcomes, key=lambda outcome: (outcome.condition, outcome.index)):
            target, method = conditions[outcome.condition]
            plan = comparison.plans and method == planner_from
            for run in load_search_run(outcome, target, method, plan, player, comparison.tidiness):
                by_key.setdefault((target.name, run.method), []).append(run)
    finally:
        if player is not None:
            player.close()
    summary, table = summary_markdown(experiment, runs_asked, by_key)
    atomic_write_text(folder / f"{experiment.name}.csv", table)
    if by_key:
        write_figures(folder, experiment.name, comparison, by_key)
    atomic_write_text(folder / "summary.md", summary)
