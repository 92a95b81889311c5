"""report.md of ``evobt experiment paper``: each of the paper's claims, what the runs measured, a verdict.

Every number is computed from the run folders (``log.csv``, ``best.json``, ``final.json``)
and every verdict follows a fixed rule that the report states next to it, so that a
claim that fails on other seeds or settings says so instead of repeating the paper.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from evobt.evaluate.api import evaluate
from evobt.experiments.definitions import FIG1, Condition, Experiment
from evobt.experiments.report import COMPLETES, SAFE_MOVES, RunData, summary_table, threshold_note
from evobt.learn.files import atomic_write_text

ByCondition = dict[str, list[RunData]]

REFERENCE_EPISODES = 100
FIGURES = {"faults": "Figure 6", "noise": "Figure 7", "safety": "Figure 8", "scenarios": "Scenarios 1 to 3"}


@dataclass(frozen=True)
class Part:
    """One sub-experiment of the paper's report: its definition and its finished runs."""

    experiment: Experiment
    by_condition: ByCondition


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims: what evobt measured, the verdict, the rule that gave it and its table."""

    statement: str
    measured: str
    verdict: str
    rule: str
    table: list[str]


def _runs(part: Part, condition: Condition) -> list[RunData]:
    return part.by_condition.get(condition.name, [])


def _majority(count: int, total: int) -> bool:
    return total > 0 and 2 * count > total


def _missing(part: Part) -> list[str]:
    return [condition.label for condition in part.experiment.conditions if not _runs(part, condition)]


def _not_measured(missing: list[str]) -> str:
    return f"not measured (no finished run: {', '.join(missing)})"


def _reached(runs: Sequence[RunData], threshold: float) -> int:
    return sum(run.episodes_to(threshold) is not None for run in runs)


def median_episodes(runs: Sequence[RunData], threshold: float) -> float | None:
    """The median over all runs of the episodes to ``threshold``, a run that never reaches it
    counting as slower than any that does; None when the median run is one of those."""
    values = [math.inf if (count := run.episodes_to(threshold)) is None else float(count) for run in runs]
    median = statistics.median(values) if values else math.inf
    return None if math.isinf(median) else median


def _episodes(value: float | None) -> str:
    return "not reached" if value is None else f"{value:,.0f}"


def reference_fitness() -> float:
    """The figure 1 tree's mean fitness without faults (only the sensor noise varies), the best known (about -15)."""
    return evaluate(FIG1, scenario=1, faults="deterministic", episodes=REFERENCE_EPISODES).fitness_mean


def _completing(runs: Sequence[RunData]) -> int:
    return sum(run.completes for run in runs)


def faults_claim(part: Part, reference: float) -> Claim:
    rule = (
        f"A run completes the task when its best tree succeeds in more than {COMPLETES:g} of its fresh episodes "
        "(final.json's success_rate). Holds: every run at every level completes. Holds in the mean only: not "
        f"every run does, but at every level the mean success rate of the best trees is above {COMPLETES:g}. "
        "Does not hold: at some level it is not."
    )
    table = [
        "| fault level | runs that complete the task | mean success rate | mean final best fitness | "
        "difference from the reference |",
        "|---|---|---|---|---|",
    ]
    counts, fitnesses, failing = [], [], []
    for condition in part.experiment.conditions:
        runs = _runs(part, condition)
        if not runs:
            continue
        success = statistics.fmean(run.success_rate for run in runs)
        fitness = statistics.fmean(run.best[-1] for run in runs)
        complete = f"{_completing(runs)}/{len(runs)}"
        counts.append(f"{condition.label} {complete}")
        fitnesses.append(f"{fitness:.2f}")
        table.append(f"| {condition.label} | {complete} | {success:.3f} | {fitness:.2f} | {fitness - reference:+.2f} |")
        if success <= COMPLETES:
            failing.append(condition.label)
    runs = [run for runs in part.by_condition.values() for run in runs]
    complete = _completing(runs)
    if missing := _missing(part):
        verdict = _not_measured(missing)
    elif failing:
        verdict = f"does not hold (mean success rate {COMPLETES:g} or less: {', '.join(failing)})"
    elif complete == len(runs):
        verdict = "holds"
    else:
        verdict = f"holds in the mean only ({complete}/{len(runs)} runs)"
    return Claim(
        "Every fault level converges (figure 6).",
        f"{complete}/{len(runs)} runs complete the task ({', '.join(counts)}); mean final best fitness per level "
        f"{', '.join(fitnesses)} (reference: {reference:.2f}, the figure 1 tree without faults).",
        verdict,
        rule,
        table,
    )


def noise_claim(part: Part) -> Claim:
    threshold = part.experiment.threshold if part.experiment.threshold is not None else -math.inf
    base, *noisy = part.experiment.conditions
    rule = (
        f"Episodes to threshold: the episodes a run used until its best fitness reached {threshold:g}; the "
        "median is over all runs, a run that never reaches it counting as slower than any that does. Slowed: "
        f"every pool with non-essential behaviors has a higher median than the {base.label} pool. Not stopped: "
        "more than half of the runs of every such pool reach the threshold. Holds: slowed, and every run of "
        "those pools reaches it. Holds in most runs: slowed and not stopped. Does not hold: otherwise."
    )
    table = ["| pool | runs reaching the threshold | median episodes to threshold |", "|---|---|---|"]
    measured = []
    medians: dict[str, float | None] = {}
    for condition in part.experiment.conditions:
        runs = _runs(part, condition)
        medians[condition.name] = median_episodes(runs, threshold)
        reached = f"{_reached(runs, threshold)}/{len(runs)}"
        median = _episodes(medians[condition.name])
        table.append(f"| {condition.label} | {reached} | {median} |")
        unit = "" if medians[condition.name] is None else " episodes"
        measured.append(f"{condition.label}: {reached} reach {threshold:g}, median {median}{unit}")

    def slower(condition: Condition) -> bool:
        here, there = medians[condition.name], medians[base.name]
        return there is not None and (here is None or here > there)

    not_slowed = [condition.label for condition in noisy if not slower(condition)]
    stopped = [c.label for c in noisy if not _majority(_reached(_runs(part, c), threshold), len(_runs(part, c)))]
    total = sum(len(_runs(part, condition)) for condition in noisy)
    reached_all = sum(_reached(_runs(part, condition), threshold) for condition in noisy)
    if missing := _missing(part):
        verdict = _not_measured(missing)
    elif not_slowed or stopped:
        reasons = [f"not slowed: {', '.join(not_slowed)}"] if not_slowed else []
        reasons += [f"most runs never reach the threshold: {', '.join(stopped)}"] if stopped else []
        verdict = f"does not hold ({'; '.join(reasons)})"
    elif reached_all == total:
        verdict = "holds"
    else:
        verdict = f"holds in most runs ({reached_all}/{total} runs)"
    return Claim(
        "The non-essential behaviors slow learning down but do not stop it (figure 7).",
        "; ".join(measured) + ".",
        verdict,
        rule,
        table,
    )


def safety_claim(part: Part) -> Claim:
    safe = [condition for condition in part.experiment.conditions if condition.overrides.get("delta", 0.0) > 0]
    rule = (
        f"A best tree takes the safe path when it holds {' or '.join(SAFE_MOVES)}. Holds: every best tree with "
        "delta above 0 does and none with delta 0 does. Holds in most runs: more than half of the best trees of "
        "each delta behave so. Does not hold: otherwise."
    )
    table = ["| condition | best trees with a safe move | of those, complete the task |", "|---|---|---|"]
    measured = []
    agree = total = 0
    majority = True
    for condition in part.experiment.conditions:
        runs = _runs(part, condition)
        users = [run for run in runs if run.uses_safe_moves]
        table.append(f"| {condition.label} | {len(users)}/{len(runs)} | {_completing(users)}/{len(users)} |")
        measured.append(f"{condition.label}: {len(users)}/{len(runs)} best trees with a safe move")
        agreeing = len(users) if condition in safe else len(runs) - len(users)
        agree += agreeing
        total += len(runs)
        majority = majority and _majority(agreeing, len(runs))
    if missing := _missing(part):
        verdict = _not_measured(missing)
    elif agree == total:
        verdict = "holds"
    elif majority:
        verdict = f"holds in most runs ({agree}/{total} runs)"
    else:
        verdict = f"does not hold ({agree}/{total} runs)"
    return Claim(
        "With delta 150 the best trees take the safe path, with delta 0 they do not (figures 8 and 9).",
        "; ".join(measured) + ".",
        verdict,
        rule,
        table,
    )


def scenarios_claim(part: Part) -> Claim:
    threshold = part.experiment.threshold if part.experiment.threshold is not None else -math.inf
    harder = [condition for condition in part.experiment.conditions if condition.overrides.get("scenario", 1) > 1]
    names = " and ".join(condition.label for condition in harder)
    rule = (
        f"Completes: as for figure 6 (success rate above {COMPLETES:g}). Holds: every run of {names} completes "
        "the task. Holds in most runs: more than half of the runs of each do. Does not hold: otherwise. The "
        "median episodes to threshold is taken as for figure 7."
    )
    table = [
        f"| scenario | runs reaching {threshold:g} | median episodes to threshold | runs that complete the task |",
        "|---|---|---|---|",
    ]
    for condition in part.experiment.conditions:
        runs = _runs(part, condition)
        table.append(
            f"| {condition.label} | {_reached(runs, threshold)}/{len(runs)} | "
            f"{_episodes(median_episodes(runs, threshold))} | {_completing(runs)}/{len(runs)} |"
        )
    measured = [
        f"{c.label}: {_reached(_runs(part, c), threshold)}/{len(_runs(part, c))} reach {threshold:g}, "
        f"{_completing(_runs(part, c))}/{len(_runs(part, c))} complete the task"
        for c in harder
    ]
    total = sum(len(_runs(part, condition)) for condition in harder)
    done = sum(_completing(_runs(part, condition)) for condition in harder)
    if missing := _missing(part):
        verdict = _not_measured(missing)
    elif done == total:
        verdict = "holds"
    elif all(_majority(_completing(_runs(part, c)), len(_runs(part, c))) for c in harder):
        verdict = f"holds in most runs ({done}/{total} runs)"
    else:
        verdict = f"does not hold ({done}/{total} runs complete the task)"
    return Claim(f"Does the paper's GP learn {names} as well?", "; ".join(measured) + ".", verdict, rule, table)


def _figure_nine(name: str, part: Part) -> list[str]:
    """The most reliable best tree of each safety condition, as the run drew it (tree.png)."""
    lines = []
    for condition in part.experiment.conditions:
        runs = _runs(part, condition)
        if not runs:
            continue
        best = max(runs, key=lambda run: (run.success_rate, -run.index))
        picture = f"{name}/{condition.name}/run-{best.index}/tree.png"
        lines += [
            f"- {condition.label}, run {best.index} (success rate {best.success_rate:.3f}): `{best.best_text}`",
            "",
            f"  ![best tree, {condition.label}]({picture})",
            "",
        ]
    return lines


def _claim_section(title: str, claim: Claim) -> list[str]:
    return [f"### {title}", "", f"Verdict: **{claim.verdict}**.", "", f"Rule: {claim.rule}", "", *claim.table, ""]


def paper_markdown(settings: dict[str, object], runs_asked: int, parts: dict[str, Part], reference: float) -> str:
    claims = [
        faults_claim(parts["faults"], reference),
        noise_claim(parts["noise"]),
        safety_claim(parts["safety"]),
    ]
    beyond = scenarios_claim(parts["scenarios"])
    command = (
        f"evobt experiment paper --runs {settings['runs']} --generations {settings['generations']} "
        f"--seed {settings['seed']} --final-episodes {settings['final_episodes']}"
    )
    lines = [
        "# The paper's experiments",
        "",
        f"`{command}`: the paper's GP (`--preset paper`) on {sum(len(p.experiment.conditions) for p in parts.values())}"
        f" conditions, runs per condition: {runs_asked}. Each sub-folder is the experiment of the same name, with its "
        "summary.md and curves.png; every number below is computed from their run folders.",
        "",
        "## The paper's claims",
        "",
        "| claim | what evobt measured | verdict |",
        "|---|---|---|",
        *(f"| {claim.statement} | {claim.measured} | **{claim.verdict}** |" for claim in claims),
        "",
    ]
    for number, claim in enumerate(claims, start=1):
        lines += _claim_section(f"{number}. {claim.statement}", claim)
    lines += [
        "## Beyond the paper: scenarios 2 and 3",
        "",
        "The paper's experiments are all of scenario 1; scenarios 2 and 3 come from the authors' code, not from a "
        "claim of the paper. The same rules answer whether its GP learns them too.",
        "",
        "| question | what evobt measured | answer |",
        "|---|---|---|",
        f"| {beyond.statement} | {beyond.measured} | **{beyond.verdict}** |",
        "",
        *_claim_section(beyond.statement, beyond),
    ]
    lines += ["## Figures and tables", ""]
    for name, part in parts.items():
        lines += [
            f"### {FIGURES[name]}: {part.experiment.title}",
            "",
            f"![{part.experiment.title}]({name}/curves.png)",
            "",
            threshold_note(part.experiment, part.by_condition) + f" All runs: [{name}/summary.md]({name}/summary.md).",
            "",
            *summary_table(part.experiment, runs_asked, part.by_condition),
            "",
        ]
        if name == "safety":
            lines += ["Figure 9: the most reliable best tree of each condition.", "", *_figure_nine(name, part)]
    return "\n".join(lines).rstrip("\n") + "\n"


def write_paper_report(folder: Path, settings: dict[str, object], runs_asked: int, parts: dict[str, Part]) -> None:
    atomic_write_text(folder / "report.md", paper_markdown(settings, runs_asked, parts, reference_fitness()))
