"""``evobt plan``: a tree planned backwards from the goal, with the task's preconditions and effects."""

from __future__ import annotations

import argparse
import json
import sys

from evobt.cli.options import add_task_options, task_from_options
from evobt.plan import make_plan


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("plan", help="plan a tree from preconditions and effects", description=__doc__)
    add_task_options(parser)
    parser.add_argument("--pool", help="the pool the tree may use (default: the run's pool for --faults)")
    parser.add_argument("--goal", nargs="+", action="extend", metavar="COND",
                        help="the conditions to reach (default: the task's own goal)")
    parser.add_argument("--no-alternatives", action="store_true",
                        help="plan only the first of the uncertain actions that make a condition true, not each in "
                        "turn (the plan the plan-racing presets start from)")
    parser.add_argument("--json", action="store_true", help="print a JSON object (tokens, goal, pool, ...)")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    plan = make_plan(task_from_options(args), faults=args.faults, pool=args.pool, goal=args.goal,
                     alternatives=not args.no_alternatives)
    if args.json:
        print(json.dumps({"tree": list(plan.tree), "text": plan.text, "goal": list(plan.goal), "pool": plan.pool,
                          "level": plan.level, "reached": plan.reached, "expansions": plan.expansions,
                          "stopped": plan.stopped}))
    else:
        print(plan.text)
    if not plan.reached:
        print(f"warning: the plan does not reach the goal in the simulated episode at {plan.level!r} ({plan.stopped})",
              file=sys.stderr)
    return 0
