"""A traced episode in the terminal: one line per tick, then what changed, then why it ended.

Each tick line gives the tick, the task's time after it (where the task keeps one), the
root's status and every leaf that ran with what it returned (``S`` success, ``F``
failure, ``R`` running); the line under it, where the tick changed the world, says what
changed.
"""

from __future__ import annotations

from evobt.engine.status import Status
from evobt.evaluate.trace_record import EpisodeTrace, Play, Tick
from evobt.export.trace_picture import ending_line, outcome_line
from evobt.genome.forms import tree_to_text

LETTERS = {Status.SUCCESS: "S", Status.FAILURE: "F", Status.RUNNING: "R"}


def _tick_lines(tick: Tick, leaves: tuple[str, ...]) -> list[str]:
    ran = "  ".join(f"{leaves[position]} {LETTERS[status]}" for position, status in tick.leaves)
    clock = f"{tick.clock:8.1f}  " if tick.clock is not None else ""
    lines = [f"{tick.number:4d}  {clock}{tick.root.name.lower():8}  {ran}"]
    said = [f"{change.name} {change.before} -> {change.after}" for change in tick.changes] + list(tick.events)
    if said:
        lines.append(" " * (16 + len(clock)) + "; ".join(said))
    return lines


def _play_lines(play: Play, leaves: tuple[str, ...]) -> list[str]:
    lines = [play.title] if play.title else []
    if play.start:
        lines.append("start: " + ", ".join(f"{name} {value}" for name, value in play.start.items()))
    clock = "time (s)  " if play.ticks and play.ticks[0].clock is not None else ""
    lines.append(f"tick  {clock}root      leaves that ran (S success, F failure, R running)")
    for tick in play.ticks:
        lines.extend(_tick_lines(tick, leaves))
    lines.append(ending_line(play) + (f" (fitness {play.fitness:.2f})" if play.fitness is not None else ""))
    return lines


def render_trace(trace: EpisodeTrace) -> str:
    """The whole trace as terminal text, ending with a newline."""
    lines = [f"tree: {tree_to_text(trace.tree)}", trace.setting, f"changes shown: {trace.world_note}"]
    for play in trace.plays:
        lines.append("")
        lines.extend(_play_lines(play, trace.leaves))
    lines.append("")
    lines.append(outcome_line(trace))
    lines.extend(f"warning: {warning}" for warning in trace.warnings)
    return "\n".join(lines) + "\n"
