"""``evobt trace``: play one episode of a tree tick by tick, exactly as scoring plays it.

Prints which leaves ran each tick and what each returned, what changed in the world and
why the episode ended; ``--output`` also writes a picture of the leaves against the
ticks (``.png``, ``.svg``) or BehaviorTree.CPP's own log of the episode (``.btlog``,
which Groot2 replays). Episode K draws from the stream of (--seed, K), as episode K of
``evobt evaluate`` does.
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path

from evobt.cli.options import add_seed_option, add_task_options, task_from_options, whole_number
from evobt.cli.run_tree import tree_text
from evobt.errors import EvobtError
from evobt.evaluate.trace import trace_episode
from evobt.export.trace_picture import trace_png, trace_svg
from evobt.export.trace_text import render_trace
from evobt.genome import read_tree
from evobt.rng import MAX_SEED

OUTPUT_SUFFIXES = (".png", ".svg", ".btlog")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser(
        "trace", help="play one episode tick by tick and show why it ends", description=__doc__
    )
    parser.add_argument("tree", help="a tree, in text or JSON form, or a run folder (its best tree)")
    add_task_options(parser)
    parser.add_argument("--episode", type=whole_number(0, MAX_SEED), required=True, metavar="K",
                        help="which episode of the scoring to play (0 is the first)")
    add_seed_option(parser)
    parser.add_argument("--sim", choices=("mujoco", "robosuite"),
                        help="play the episode in physics: evobt's MuJoCo or robosuite's Tiago (pickplace only)")
    parser.add_argument("-o", "--output", action="append", default=[], metavar="FILE",
                        help="also write FILE: .png or .svg (a picture), .btlog (BehaviorTree.CPP's log); repeatable")
    parser.set_defaults(run=run)


def _outputs(args: argparse.Namespace) -> list[Path]:
    paths = [Path(name) for name in args.output]
    for path in paths:
        if path.suffix not in OUTPUT_SUFFIXES:
            raise EvobtError(f"cannot tell what to write to {path}: its name must end in {', '.join(OUTPUT_SUFFIXES)}")
        if not path.parent.resolve().is_dir():
            raise EvobtError(f"cannot write {path}: no such directory")
    logs = any(path.suffix == ".btlog" for path in paths)
    if logs and args.sim is not None:
        raise EvobtError(f"a .btlog records BehaviorTree.CPP playing the task's own simulator, not {args.sim}")
    if logs and importlib.util.find_spec("behaviortreepy") is None:
        raise EvobtError("a .btlog is written by BehaviorTree.CPP: pip install 'evobt[interop]'")
    return paths


def _write(path: Path, data: bytes) -> None:
    try:
        path.write_bytes(data)
    except OSError as exc:
        raise EvobtError(f"cannot write {path}: {exc.strerror or exc}") from None


def run(args: argparse.Namespace) -> int:
    if args.task in ("mujoco", "robosuite"):
        raise EvobtError(f"the {args.task} task is traced as --task pickplace --sim {args.task} "
                         "(its leaves are watched there)")
    if args.sim is not None and args.task != "pickplace":
        raise EvobtError(f"--sim {args.sim} plays the pickplace task only")
    outputs = _outputs(args)
    task = task_from_options(args)
    tree = read_tree(tree_text(args.tree), task.vocabulary)
    faults = args.faults or ("deterministic" if args.task == "pickplace" else task.default_faults)
    if args.sim == "mujoco":
        from evobt.sims.mujoco_trace import trace_mujoco

        trace = trace_mujoco(tree, args.scenario or 1, faults, args.seed, args.episode)
    elif args.sim == "robosuite":
        from evobt.sims.robosuite.task import trace_robosuite

        trace = trace_robosuite(tree, args.scenario or 1, faults, args.seed, args.episode)
    else:
        trace = trace_episode(tree, task, faults, args.seed, args.episode)
    sys.stdout.write(render_trace(trace))
    for path in outputs:
        if path.suffix == ".btlog":
            from evobt.interop.btlog import write_btlog

            write_btlog(trace, task, path)
        else:
            _write(path, trace_png(trace) if path.suffix == ".png" else trace_svg(trace).encode("utf-8"))
        print(f"wrote {path}")
    return 0
