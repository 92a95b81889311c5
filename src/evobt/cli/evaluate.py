"""``evobt evaluate``: score trees on a task (the paper's pick-and-place unless --task names another)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from evobt.cli.options import add_seed_option, add_task_options, task_from_options, whole_number
from evobt.cli.run_tree import tree_text
from evobt.cli.tree_file import read_tree_lines
from evobt.errors import EvobtError, TreeError
from evobt.evaluate import evaluate_many, get_evaluator
from evobt.evaluate.api import Evaluation
from evobt.genome import read_tree, read_valid_tree
from evobt.genome.tokens import Tree
from evobt.tasks.base import Task
from evobt.tasks.pickplace.pools import pool
from evobt.tasks.pickplace.task import PickPlaceTask


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("evaluate", help="score trees", description=__doc__)
    parser.add_argument("tree", nargs="?", help="a tree, in text or JSON form, or a run folder (its best tree)")
    parser.add_argument("--input", type=Path, help="a file with one tree per line")
    add_task_options(parser)
    parser.add_argument("--episodes", type=whole_number(1, 10_000_000), default=20, help="episodes (default 20)")
    add_seed_option(parser)
    parser.add_argument("--engine", default="auto", help="evaluator: auto, reference, fast, ... (default auto)")
    parser.add_argument("--check", action="store_true", help="also enforce the structural rules of learning")
    parser.add_argument("--pool", help="with --check: the pool every leaf must belong to")
    parser.add_argument("--json", action="store_true", help="one JSON object per tree")
    parser.set_defaults(run=run)


def _pool_leaves(task: Task, name: str | None) -> tuple[str, ...] | None:
    if name is None:
        return None
    if isinstance(task, PickPlaceTask):
        return pool(name).leaves
    if name not in task.pools:
        raise EvobtError(f"unknown pool {name!r} of task {task.name}; known pools: {', '.join(task.pools)}")
    return task.pools[name].leaves


def _parse(sources: list[tuple[str, str]], args: argparse.Namespace, task: Task) -> list[Tree]:
    leaves = _pool_leaves(task, args.pool)
    vocabulary = task.vocabulary
    trees = []
    for where, text in sources:
        try:
            tree = read_valid_tree(text, vocabulary, leaves) if args.check else read_tree(text, vocabulary)
        except TreeError as exc:
            raise TreeError(f"{where}{exc}") from None
        trees.append(tree)
    return trees


def _print_table(results: list[Evaluation]) -> None:
    print(f"{'fitness_mean':>14} {'fitness_std':>12} {'completed':>9} {'episodes':>8} {'length':>6}  tree")
    for result in results:
        s = result.summary()
        print(
            f"{s['fitness_mean']:14.3f} {s['fitness_std']:12.3f} {s['completed_fraction']:9.3f} "
            f"{s['episodes']:8d} {s['length']:6d}  {s['tree']}"
        )


def run(args: argparse.Namespace) -> int:
    if (args.tree is None) == (args.input is None):
        raise EvobtError("give either a TREE or --input FILE")
    if args.pool and not args.check:
        raise EvobtError("--pool goes with --check")
    pickplace = args.task == "pickplace"
    task = task_from_options(args)
    sources = read_tree_lines(args.input) if args.input else [("", tree_text(args.tree))]
    trees = _parse(sources, args, task)
    results = evaluate_many(
        trees,
        task=task if not pickplace else "pickplace",
        scenario=args.scenario or 1 if pickplace else 1,  # another task took its scenario and delta when made
        faults=args.faults,
        delta=args.delta or 0.0 if pickplace else 0.0,
        episodes=args.episodes,
        seed=args.seed,
        engine=get_evaluator(args.engine) if pickplace else args.engine,
    )
    if args.json:
        for result in results:
            print(json.dumps(result.summary()))
    else:
        _print_table(results)
    sys.stdout.flush()
    return 0
