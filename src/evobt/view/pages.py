"""What each page shows, as JSON: a run, a tree, a traced episode, a BT.CPP log, an experiment.

Trees go to the page as their nodes in prefix order (each with its parent, kind, label
and, for a leaf, its position among the leaves, which is how a trace names it), so the
page draws any depth without recursion and colours a traced leaf by its position.
"""

from __future__ import annotations

import xml.etree.ElementTree as ElementTree
from collections.abc import Callable
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.trace import trace_episode
from evobt.evaluate.trace_record import EpisodeTrace
from evobt.genome import read_tree
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, is_condition_name
from evobt.tasks.base import Task
from evobt.view.folders import (
    MAX_FILE_BYTES,
    find_folders,
    is_live,
    read_config,
    read_history,
    read_json,
    read_log,
    read_text,
    summarize_run,
)

CURVE_COLUMNS = ("generation", "episodes", "best_fitness", "mean_fitness", "best_length", "wall_s")
FILM_SUFFIXES = (".png", ".gif", ".mp4", ".webm")
MAX_TICKS_SHOWN = 5000
"""Ticks of an episode sent to the page (the longest episodes are cut, and say so)."""


def tree_nodes(tokens: list[str] | tuple[str, ...]) -> list[dict[str, Any]]:
    """A well-formed token list as nodes in prefix order."""
    nodes: list[dict[str, Any]] = []
    stack: list[int] = []
    leaves = 0
    for token in tokens:
        if token == UP:
            stack.pop()
            continue
        parent = stack[-1] if stack else -1
        if token in (SEQUENCE, FALLBACK):
            nodes.append({"parent": parent, "kind": "sequence" if token == SEQUENCE else "fallback",
                          "label": "→" if token == SEQUENCE else "?"})
            stack.append(len(nodes) - 1)
        else:
            nodes.append({"parent": parent, "kind": "condition" if is_condition_name(token) else "action",
                          "label": token, "leaf": leaves})
            leaves += 1
    return nodes


def text_tokens(text: str) -> list[str]:
    """A tree's text form as tokens, checked well formed against no vocabulary."""
    tokens = text.split()
    depth = 0
    for index, token in enumerate(tokens):
        if token in (SEQUENCE, FALLBACK):
            depth += 1
        elif token == UP:
            depth -= 1
            if depth < 0:
                raise EvobtError("not a well-formed tree: a ')' closes nothing")
        elif depth == 0 and index:
            raise EvobtError("not a well-formed tree: tokens follow the closed root")
    if depth or not tokens:
        raise EvobtError("not a well-formed tree: a control node is not closed")
    return tokens


def run_page(root: Path, relative: str, since: int = 0) -> dict[str, Any]:
    """Everything the page of one run shows; ``since`` rows of its curve the page already has."""
    folder = root / relative
    notices: list[str] = []
    log = _noted(lambda: read_log(folder), "log.csv", notices, [])
    page: dict[str, Any] = {"summary": summarize_run(root, relative, log), "notices": notices}
    meta = _optional(folder / "meta.json", notices) or {}
    page["live"] = is_live(folder, meta)
    page["meta"] = meta
    page["rows"] = len(log)
    page["curve"] = {name: [row.get(name) for row in log[since:]] for name in CURVE_COLUMNS}
    page["since"] = since
    history = _noted(lambda: read_history(folder), "history.tsv", notices, [])
    page["history"] = history
    final = _optional(folder / "final.json", notices)
    page["final"] = final
    best_text = final.get("text") if isinstance(final, dict) else (history[-1]["tree"] if history else None)
    page["tree"] = None
    if isinstance(best_text, str):
        try:
            page["tree"] = {"text": best_text, "nodes": tree_nodes(text_tokens(best_text))}
        except EvobtError as exc:
            notices.append(f"best tree: {exc}")
    try:
        page["config_text"] = read_text(folder / "config.toml")
        page["config"] = read_config(folder)
    except (OSError, EvobtError) as exc:
        page["config_text"], page["config"] = "", {}
        notices.append(f"config.toml: {exc}")
    page["films"] = sorted(path.name for path in folder.iterdir()
                           if path.is_file() and path.suffix in FILM_SUFFIXES and "film" in path.name)
    page["pictures"] = sorted(path.name for path in folder.iterdir()
                              if path.is_file() and path.suffix == ".png" and "film" not in path.name)
    return page


def _noted(read: Callable[[], Any], name: str, notices: list[str], default: Any) -> Any:
    """What ``read`` gives, or ``default`` and a notice naming the file ``name`` and why."""
    try:
        return read()
    except (OSError, EvobtError) as exc:
        notices.append(f"{name}: {exc}")
        return default


def _optional(path: Path, notices: list[str]) -> Any:
    """A JSON file of the folder, None where it is missing or unreadable (with a notice)."""
    return _noted(lambda: read_json(path), path.name, notices, None) if path.exists() else None


def runs_page(root: Path) -> dict[str, Any]:
    found = find_folders(root)
    return {"runs": [summarize_run(root, relative) for relative in found.runs], "experiments": found.experiments}


def experiment_page(root: Path, relative: str) -> dict[str, Any]:
    """An experiment's report, its runs by condition, and each condition's mean curve."""
    folder = root / relative
    notices: list[str] = []
    described = _optional(folder / "experiment.json", notices) or {}
    report = "\n\n".join(read_text(folder / name) for name in ("report.md", "summary.md") if (folder / name).exists())
    conditions: dict[str, list[dict[str, Any]]] = {}
    for run in find_folders(folder).runs:
        if run == ".":
            continue
        condition = run.split("/")[0] if "/" in run else "."
        path = run if relative == "." else f"{relative}/{run}"
        conditions.setdefault(condition, []).append(summarize_run(folder, run) | {"path": path})
    curves = {condition: _mean_curve([root / row["path"] for row in rows]) for condition, rows in conditions.items()}
    figures = sorted(path.relative_to(folder).as_posix() for path in folder.rglob("*.png")
                     if "run-" not in path.as_posix() and path.stat().st_size < MAX_FILE_BYTES)
    return {"path": relative, "experiment": described, "report": report, "conditions": conditions,
            "curves": curves, "figures": figures, "notices": notices}


def _mean_curve(folders: list[Path]) -> dict[str, list[float]]:
    """Best fitness against episodes, averaged over runs at the episodes of the first
    run's rows (each run's last value carried forward), as the paper's figures average."""
    logs = []
    for folder in folders:
        try:
            rows = read_log(folder)
        except (OSError, EvobtError):
            continue
        if rows:
            logs.append(rows)
    if not logs:
        return {"episodes": [], "best_fitness": []}
    grid = sorted({row["episodes"] for rows in logs for row in rows})
    step = max(1, len(grid) // 400)
    grid = grid[::step]
    means = []
    for episodes in grid:
        values = []
        for rows in logs:
            reached = [row["best_fitness"] for row in rows if row["episodes"] <= episodes]
            if reached:
                values.append(reached[-1])
        means.append(sum(values) / len(values) if values else None)
    return {"episodes": grid, "best_fitness": means}


def trace_page(tree_text: str, task: Task, faults: str, seed: int, episode: int) -> dict[str, Any]:
    """One episode played tick by tick (what ``evobt trace`` prints), for the slider."""
    tree = read_tree(tree_text, task.vocabulary)
    return trace_json(trace_episode(tree, task, faults, seed, episode))


def trace_json(trace: EpisodeTrace) -> dict[str, Any]:
    plays = []
    for play in trace.plays:
        ticks = [{"number": tick.number, "leaves": [[position, status.name] for position, status in tick.leaves],
                  "root": tick.root.name, "changes": [[c.name, c.before, c.after] for c in tick.changes],
                  "events": list(tick.events), "clock": tick.clock} for tick in play.ticks[:MAX_TICKS_SHOWN]]
        plays.append({"title": play.title, "start": play.start, "ticks": ticks, "cut": len(play.ticks) > len(ticks),
                      "ending": play.ending.describe(), "goal": play.goal, "fitness": play.fitness})
    return {"tree": {"text": " ".join(trace.tree), "nodes": tree_nodes(trace.tree)}, "setting": trace.setting,
            "faults": trace.faults, "seed": trace.seed, "episode": trace.episode, "plays": plays,
            "completed": trace.completed, "fitness": trace.fitness, "world_note": trace.world_note,
            "warnings": list(trace.warnings)}


CONTROL_TAGS = {"Sequence", "ReactiveSequence", "SequenceWithMemory", "Fallback", "ReactiveFallback", "Parallel",
                "IfThenElse", "WhileDoElse", "Inverter", "RetryUntilSuccessful", "Repeat", "ForceSuccess",
                "ForceFailure", "KeepRunningUntilFailure", "SubTree"}


def xml_nodes(xml: str) -> tuple[list[dict[str, Any]], dict[int, int]]:
    """The nodes of a BehaviorTree.CPP XML tree (the first ``BehaviorTree``), and each
    ``_uid`` (a log's name of a node) -> its index. Parsed without entities or DTDs."""
    if "<!DOCTYPE" in xml or "<!ENTITY" in xml:
        raise EvobtError("a BehaviorTree.CPP tree with a DTD or entities is refused")
    try:
        top = ElementTree.fromstring(xml)
    except ElementTree.ParseError as exc:
        raise EvobtError(f"not XML: {exc}") from None
    tree = top if top.tag == "BehaviorTree" else top.find("BehaviorTree")
    if tree is None or not len(tree):
        raise EvobtError("no BehaviorTree element with a node in it")
    nodes: list[dict[str, Any]] = []
    uids: dict[int, int] = {}
    pending: list[tuple[ElementTree.Element, int]] = [(tree[0], -1)]
    leaves = 0
    while pending:
        element, parent = pending.pop()
        tag = element.tag
        name = element.get("name") or element.get("ID") or tag
        control = tag in CONTROL_TAGS or len(element) > 0
        node: dict[str, Any] = {"parent": parent, "label": name if name == tag else f"{name}",
                                "kind": _xml_kind(tag, control)}
        if not control:
            node["leaf"] = leaves
            leaves += 1
        nodes.append(node)
        if "_uid" in element.attrib:
            try:
                uids[int(element.get("_uid", ""))] = len(nodes) - 1
            except ValueError:
                raise EvobtError(f"a node with a _uid that is not a number: {element.get('_uid')!r}") from None
        for child in reversed(list(element)):
            pending.append((child, len(nodes) - 1))
    return nodes, uids


def _xml_kind(tag: str, control: bool) -> str:
    if "Fallback" in tag:
        return "fallback"
    if "Sequence" in tag:
        return "sequence"
    if control:
        return "decorator"
    return "condition" if "Condition" in tag or tag.endswith("?") else "action"


def xml_page(data: bytes) -> dict[str, Any]:
    if len(data) > MAX_FILE_BYTES:
        raise EvobtError("the file is too large")
    nodes, _uids = xml_nodes(data.decode("utf-8", errors="replace"))
    return {"tree": {"text": "", "nodes": nodes}}


def btlog_page(data: bytes) -> dict[str, Any]:
    """A FileLogger2 log: its tree, and each transition as (time in s, node index, status)."""
    from evobt.interop.btlog_format import read_btlog

    log = read_btlog(data)
    nodes, uids = xml_nodes(log.xml)
    transitions = []
    for transition in log.transitions:
        index = uids.get(transition.uid)
        if index is not None:
            transitions.append([transition.microseconds / 1e6, index, transition.status])
    return {"tree": {"text": "", "nodes": nodes}, "transitions": transitions}
