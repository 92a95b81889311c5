"""``evobt model``: fit a task's cheap model from its detailed episodes, and check it.

``evobt model fit --task mujoco --episodes 400 --out model.json`` plays the planner's
tree (where the task declares preconditions and effects), your ``--trees`` and random
trees in the detailed task, records each action's steps as abstract states, and writes
the model; ``evobt learn --task model:model.json`` learns in it. ``evobt model check
model.json --task mujoco`` scores random and named trees in the model, the task's
hand-written state machine and the detailed task on the same episodes, and prints each
model's rank correlation with the detailed fitness (docs/model.md).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from evobt.cli.options import add_seed_option, non_negative_number, whole_number
from evobt.cli.run_tree import tree_text
from evobt.cli.tree_file import read_tree_lines
from evobt.errors import EvobtError, TreeError
from evobt.evaluate.workers import available_cores
from evobt.fitting.check import check_model, check_trees
from evobt.fitting.fit import exploratory_fit
from evobt.fitting.play import DetailedTask
from evobt.genome.forms import read_valid_tree
from evobt.genome.tokens import Tree
from evobt.tasks.fitted.model import save_model
from evobt.tasks.fitted.task import FittedTask
from evobt.tasks.registry import scenario_options

DOCS_TREES = (
    "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )",
    "f( task_done? s( f( have_block? s( localise tuck up move_pick0 down pick ) ) up localise move_place down place )"
    " tuck )",
)
"""The docs' hand-written tree (the paper's Fig. 1) and a learned one (docs/transfer.md's
scenario 1, stoch3, seed 1), which ``model check`` always scores."""


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("model", help="fit a task's cheap model from its detailed episodes, and check it",
                                 description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    actions = parser.add_subparsers(dest="model_command", metavar="ACTION", parser_class=type(parser))
    actions.required = True
    fit = actions.add_parser("fit", help="play trees in a detailed task and write the model they show")
    _detailed_options(fit)
    fit.add_argument("--episodes", type=whole_number(1, 1_000_000), required=True, metavar="N",
                     help="detailed episodes to play")
    fit.add_argument("--out", type=Path, required=True, metavar="FILE", help="the model file to write (model.json)")
    fit.set_defaults(run=run_fit)
    check = actions.add_parser("check", help="rank trees in a model, the state machine and the detailed task")
    check.add_argument("model", help="a model file written by 'evobt model fit'")
    _detailed_options(check)
    check.add_argument("--random-trees", type=whole_number(0, 100_000), default=200, metavar="N",
                       help="random well-formed trees to score (default 200)")
    check.add_argument("--episodes", type=whole_number(1, 100_000), default=5, metavar="N",
                       help="episodes per tree in each model and the detailed task (default 5)")
    check.add_argument("--json", action="store_true", help="print a JSON object, with each tree's scores")
    check.set_defaults(run=run_check)


def _detailed_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default="mujoco", help="the detailed task (default mujoco; or package.module:NAME)")
    parser.add_argument("--scenario", type=int, choices=(1, 2, 3), help="pickplace and mujoco scenario (default 1)")
    parser.add_argument("--faults", help="fault level (default: the task's own)")
    parser.add_argument("--delta", type=non_negative_number, help="weight of the failure sum (default 0)")
    add_seed_option(parser)
    parser.add_argument("--trees", type=Path, metavar="FILE",
                        help="more trees to play, one a line (text or JSON form, or a run folder)")
    parser.add_argument("--workers", type=whole_number(0, 4096), default=0, metavar="N",
                        help="processes that play the detailed episodes (default 0: one per core)")


def _detailed(args: argparse.Namespace) -> tuple[DetailedTask, str]:
    detailed = DetailedTask(args.task, scenario_options(args.scenario, args.delta))
    task = detailed.load()
    faults = args.faults or task.default_faults
    if faults not in task.fault_levels:
        raise EvobtError(f"unknown fault level {faults!r}; task {args.task!r} has {', '.join(task.fault_levels)}")
    return detailed, faults


def _given_trees(path: Path | None, detailed: DetailedTask) -> list[Tree]:
    if path is None:
        return []
    vocabulary = detailed.load().vocabulary
    trees = []
    for where, line in read_tree_lines(path):
        try:
            trees.append(read_valid_tree(tree_text(line.strip()), vocabulary))
        except TreeError as exc:
            raise EvobtError(f"{where}{exc}") from None
    return trees


def _workers(value: int) -> int:
    return value or available_cores()


def run_fit(args: argparse.Namespace) -> int:
    detailed, faults = _detailed(args)
    fit = exploratory_fit(detailed, faults, args.seed, args.episodes, _workers(args.workers),
                          _given_trees(args.trees, detailed))
    save_model(fit.model, args.out)
    model = fit.model
    completed = sum(log.completed for log in fit.logs)
    print(f"fitted {len(fit.logs)} detailed episodes of {args.task!r} at {faults!r} in {fit.wall_s:.1f} s "
          f"({completed} completed): {model.source['steps']} steps, {len(model.states)} states, "
          f"{len(model.transitions)} pairs of state and action -> {args.out}", file=sys.stderr)
    return 0


def run_check(args: argparse.Namespace) -> int:
    detailed, faults = _detailed(args)
    fitted = FittedTask.from_file(args.model)
    if fitted.fitted_faults != faults:
        raise EvobtError(f"{args.model} was fitted at {fitted.fitted_faults!r}, not {faults!r}")
    task = detailed.load()
    named = [read_valid_tree(text, task.vocabulary) for text in DOCS_TREES]
    named += [t for t in _given_trees(args.trees, detailed) if t not in named]
    trees = check_trees(task.pools[fitted.default_pool].leaves, args.random_trees, named)
    report = check_model(fitted, detailed, faults, trees, len(named), args.episodes, args.seed,
                         _workers(args.workers))
    if args.json:
        print(json.dumps(report.as_dict()))
        return 0
    print(f"{len(report.trees)} trees, {report.episodes} episodes each, in the fitted model "
          f"({report.source.get('episodes')} detailed episodes) and in {args.task!r} at {faults!r}")
    print(f"  fitted model:        rank correlation {report.fitted_correlation:.3f}, success error "
          f"mean {report.fitted_success_error[0]:.3f}, largest {report.fitted_success_error[1]:.3f}; "
          f"{report.fallback_share:.1%} of its steps on fallbacks")
    if report.hand_written_correlation is not None and report.hand_written_success_error is not None:
        print(f"  hand-written model:  rank correlation {report.hand_written_correlation:.3f}, success error "
              f"mean {report.hand_written_success_error[0]:.3f}, largest {report.hand_written_success_error[1]:.3f}")
    for row in report.trees:
        if row.named:
            hand = "" if row.hand_written is None else f", state machine {row.hand_written[1]:.2f}"
            print(f"  {row.text}: success detailed {row.detailed[1]:.2f}, fitted {row.fitted[1]:.2f}{hand}")
    return 0
