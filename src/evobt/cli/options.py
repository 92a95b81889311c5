"""Argument types shared by the sub-commands: each bad value is a one-line error."""

from __future__ import annotations

import argparse
import math

from evobt.gp.presets import OFFERED_PRESETS, PRESETS
from evobt.rng import MAX_SEED
from evobt.tasks.base import Task
from evobt.tasks.pickplace.faults import FAULT_LEVELS
from evobt.tasks.pickplace.task import PickPlaceTask
from evobt.tasks.registry import load_task


def whole_number(low: int, high: int | None = None):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
        if value < low or (high is not None and value > high):
            bound = f"from {low} to {high}" if high is not None else f"at least {low}"
            raise argparse.ArgumentTypeError(f"{value} is out of range ({bound})")
        return value

    return parse


def preset_name(text: str) -> str:
    """A preset: one offered now, or one an earlier version offered (their run folders name them)."""
    if text not in PRESETS:
        raise argparse.ArgumentTypeError(f"unknown preset {text!r}; known presets: {', '.join(OFFERED_PRESETS)}")
    return text


_UNITS = {"s": 1.0, "m": 60.0, "h": 3600.0, "d": 86400.0}


def duration(text: str) -> float:
    """Seconds from ``90``, ``90s``, ``15m``, ``2h`` or ``1h30m``."""
    rest, total = text.strip().lower(), 0.0
    try:
        if rest and rest[-1].isdigit():
            total, rest = float(rest), ""
        while rest:
            number = len(rest) - len(rest.lstrip("0123456789."))
            if not number or rest[number] not in _UNITS:
                raise ValueError
            total += float(rest[:number]) * _UNITS[rest[number]]
            rest = rest[number + 1 :]
    except (ValueError, IndexError):
        raise argparse.ArgumentTypeError(f"{text!r} is not a duration such as 90s, 15m, 2h or 1h30m") from None
    if not math.isfinite(total) or total <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a positive duration")
    return total


def add_worker_options(parser: argparse.ArgumentParser, what: str) -> None:
    """--workers, --executor and --ray-address: where a run's episodes are scored."""
    parser.add_argument(
        "--workers", type=whole_number(0, 4096), metavar="N",
        help=f"processes that score {what} (default 0: one per core; 1: this process only)",
    )
    parser.add_argument("--executor", choices=("local", "ray"), help="local processes (default) or Ray tasks")
    parser.add_argument("--ray-address", metavar="ADDR", help="join this Ray cluster (default: a private instance)")


def worker_values(args: argparse.Namespace) -> dict[str, object]:
    """The configuration values of the worker options given."""
    values: dict[str, object] = {}
    if args.workers is not None:
        values["workers"] = args.workers
    if args.executor is not None:
        values["executor"] = args.executor
    if args.ray_address is not None:
        values["ray_address"] = args.ray_address
        values.setdefault("executor", "ray")
    return values


def share(text: str) -> float:
    """A number from 0 to 1 (a success rate)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"{value} is not from 0 to 1")
    return value


def non_negative_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be a finite number >= 0")
    return value


def add_task_options(parser: argparse.ArgumentParser) -> None:
    """--task, and the pick-and-place options (left None when not given, so that another task can refuse them)."""
    parser.add_argument(
        "--task",
        default="pickplace",
        help="pickplace (default), bricks, bricks-clutter, microwave, mujoco, or package.module:NAME",
    )
    parser.add_argument("--scenario", type=int, choices=(1, 2, 3), help="pickplace and mujoco scenario (default 1)")
    parser.add_argument(
        "--faults",
        help=f"fault level (pickplace: {', '.join(FAULT_LEVELS)}; default deterministic; other tasks: their default)",
    )
    parser.add_argument(
        "--delta", type=non_negative_number, help="pickplace and mujoco: weight of the failure sum (default 0)"
    )


def task_from_options(args: argparse.Namespace) -> Task:
    """The task of --task, with --scenario and --delta for the tasks that take them (pickplace, mujoco)."""
    if args.task == "pickplace":
        return PickPlaceTask(args.scenario or 1, args.delta or 0.0)
    given = {name: value for name, value in (("scenario", args.scenario), ("delta", args.delta)) if value is not None}
    return load_task(args.task, **given)


def add_seed_option(parser: argparse.ArgumentParser, default: int = 0) -> None:
    parser.add_argument("--seed", type=whole_number(0, MAX_SEED), default=default, help=f"seed (default {default})")
