"""``evobt plan``: a tree planned backwards from the goal, with the task's preconditions and effects.

At a fault level where actions fail or the start varies, the plan is then repaired on
sampled episodes of that level, drawn from ``--seed`` (the plan a learning run with that
seed starts from); ``--tidy`` gives the plan for the tidy start alone.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys

from evobt.cli.options import add_task_options, task_from_options, whole_number
from evobt.plan import Plan, make_plan
from evobt.rng import MAX_SEED


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("plan", help="plan a tree from preconditions and effects", description=__doc__)
    add_task_options(parser)
    parser.add_argument("--pool", help="the pool the tree may use (default: the run's pool for --faults)")
    parser.add_argument("--goal", nargs="+", action="extend", metavar="COND",
                        help="the conditions to reach (default: the task's own goal)")
    parser.add_argument("--no-alternatives", action="store_true",
                        help="plan only the first of the uncertain actions that make a condition true, not each in "
                        "turn (the plan the plan-racing presets start from)")
    parser.add_argument("--tidy", action="store_true",
                        help="the plan for the tidy start only, not repaired on sampled episodes of --faults")
    parser.add_argument("--seed", type=whole_number(0, MAX_SEED), default=0,
                        help="the seed of the sampled episodes of the repair, as a learning run's (default 0)")
    parser.add_argument("--json", action="store_true", help="print a JSON object (tokens, goal, pool, ...)")
    parser.set_defaults(run=run)


def repair_line(plan: Plan) -> str:
    """What repairing the plan did, in one line ('' if it was not repaired)."""
    repair = plan.repair
    if repair is None:
        return ""
    return (f"repaired on {repair.episodes} sampled episodes of {repair.level!r} (seed {repair.seed}): it completes "
            f"{repair.completed} of them, the tidy plan {repair.completed_before}; {repair.expansions} "
            f"expansion{'' if repair.expansions == 1 else 's'} kept; {repair.outcome}; {repair.played} episodes played")


def run(args: argparse.Namespace) -> int:
    plan = make_plan(task_from_options(args), faults=args.faults, pool=args.pool, goal=args.goal,
                     alternatives=not args.no_alternatives, repair=not args.tidy, seed=args.seed)
    if args.json:
        print(json.dumps({"tree": list(plan.tree), "text": plan.text, "goal": list(plan.goal), "pool": plan.pool,
                          "level": plan.level, "reached": plan.reached, "expansions": plan.expansions,
                          "stopped": plan.stopped,
                          "repair": dataclasses.asdict(plan.repair) if plan.repair is not None else None}))
    else:
        print(plan.text)
        if plan.repair is not None:
            print(repair_line(plan), file=sys.stderr)
    if not plan.reached:
        print(f"warning: the plan does not reach the goal in the simulated episode at {plan.level!r} ({plan.stopped})",
              file=sys.stderr)
    return 0
