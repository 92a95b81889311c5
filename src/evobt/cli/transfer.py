"""``evobt transfer``: the same tree in physics (evobt's MuJoCo, or robosuite's Tiago with
``--sim robosuite``) and in the state machine, side by side."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from evobt.cli.options import add_seed_option, whole_number
from evobt.cli.run_tree import tree_text
from evobt.errors import EvobtError
from evobt.genome import read_tree
from evobt.tasks.pickplace.behaviors import VOCABULARY

MAX_TRANSFER_EPISODES = 10_000
SIM_NAMES = {"mujoco": "MuJoCo", "robosuite": "robosuite"}


def register(commands: argparse._SubParsersAction) -> None:
    from evobt.tasks.pickplace.faults import FAULT_LEVELS

    parser = commands.add_parser(
        "transfer", help="run a tree in a physics simulator and compare with the state machine", description=__doc__
    )
    parser.add_argument("tree", help="a tree, in text or JSON form, or a run folder (its best tree)")
    parser.add_argument("--scenario", type=int, choices=(1, 2, 3), default=1, help="task scenario (default 1)")
    parser.add_argument(
        "--faults", choices=tuple(FAULT_LEVELS), default="deterministic", help="fault level (default deterministic)"
    )
    parser.add_argument(
        "--episodes",
        type=whole_number(1, MAX_TRANSFER_EPISODES),
        default=20,
        help="episodes per simulator (default 20)",
    )
    parser.add_argument("--sim", choices=("mujoco", "robosuite"), default="mujoco",
                        help="physics: evobt's MuJoCo simulator (default) or robosuite's Tiago")
    add_seed_option(parser)
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.add_argument("--render", type=Path, metavar="FILE.png", help="save a filmstrip of episode 0's key frames")
    parser.set_defaults(run=run)


def _rate(summary: dict) -> str:
    lo, hi = summary["ci95"]
    return f"{summary['success_rate']:.3f} [{lo:.3f}, {hi:.3f}]"


def _time(summary: dict) -> str:
    return "-" if summary["mean_time_s"] is None else f"{summary['mean_time_s']:.1f}"


def _print_table(report: dict, args: argparse.Namespace, tree: str) -> None:
    physics, machine = report[args.sim], report["state_machine"]
    print(f"tree: {tree}")
    print(f"scenario {args.scenario}, faults {args.faults}, {report['episodes']} episodes, seed {args.seed}")
    print(f"{'':28}{SIM_NAMES[args.sim]:>24}{'state machine':>24}")
    print(f"{'success rate [95 % CI]':28}{_rate(physics):>24}{_rate(machine):>24}")
    print(f"{'mean task time (s)':28}{_time(physics):>24}{_time(machine):>24}")
    actions = sorted(set(physics["failures"]) | set(machine["failures"]))
    print("failures per action" + ("" if actions else f"{'none':>33}{'none':>24}"))
    for action in actions:
        print(f"  {action:26}{physics['failures'].get(action, 0):>24}{machine['failures'].get(action, 0):>24}")


def run(args: argparse.Namespace) -> int:
    tree = read_tree(tree_text(args.tree), VOCABULARY)
    if args.render is not None and not args.render.parent.resolve().is_dir():
        raise EvobtError(f"cannot write {args.render}: no such directory")
    if args.sim == "mujoco":
        from evobt.sims.mujoco.lib import load_mujoco

        load_mujoco()
    from evobt.sims.mujoco.transfer import transfer

    report = transfer(
        tree, scenario=args.scenario, faults=args.faults, episodes=args.episodes, seed=args.seed, render=args.render,
        sim=args.sim,
    ).as_dict()
    if args.json:
        print(json.dumps(report))
    else:
        _print_table(report, args, " ".join(tree))
        if args.render is not None:
            print(f"filmstrip saved to {args.render}")
    return 0
