"""Argument types shared by the sub-commands: each bad value is a one-line error."""

from __future__ import annotations

import argparse
import math

from evobt.errors import EvobtError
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
        "--task", default="pickplace",
        help="pickplace (default), bricks, bricks-clutter, microwave, or package.module:NAME",
    )
    parser.add_argument("--scenario", type=int, choices=(1, 2, 3), help="pickplace scenario (default 1)")
    parser.add_argument(
        "--faults",
        help=f"fault level (pickplace: {', '.join(FAULT_LEVELS)}; default deterministic; other tasks: their default)",
    )
    parser.add_argument("--delta", type=non_negative_number, help="pickplace: weight of the failure sum (default 0)")


def task_from_options(args: argparse.Namespace) -> Task:
    """The task of --task, with --scenario and --delta for pickplace (refused for any other)."""
    if args.task == "pickplace":
        return PickPlaceTask(args.scenario or 1, args.delta or 0.0)
    if args.scenario is not None or args.delta is not None:
        raise EvobtError("--scenario and --delta are options of the pickplace task only")
    return load_task(args.task)


def add_seed_option(parser: argparse.ArgumentParser, default: int = 0) -> None:
    parser.add_argument("--seed", type=whole_number(0, MAX_SEED), default=default, help=f"seed (default {default})")
