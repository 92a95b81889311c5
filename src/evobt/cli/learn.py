"""``evobt learn``: evolve a behavior tree and write a run folder."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evobt.cli.init_sources import initial_trees
from evobt.cli.options import (
    add_worker_options,
    duration,
    non_negative_number,
    preset_name,
    share,
    whole_number,
    worker_values,
)
from evobt.errors import EvobtError
from evobt.gp.config import load_config_file, make_config, with_overrides
from evobt.gp.presets import OFFERED_PRESETS
from evobt.learn import learn, resume
from evobt.rng import MAX_SEED
from evobt.tasks.pickplace.faults import FAULT_LEVELS

# Flags that map one to one onto configuration keys.
CONFIG_FLAGS = (
    "task", "scenario", "faults", "pool", "delta", "generations", "population", "episode_budget", "seed", "preset",
    "target_fitness",
)


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("learn", help="learn a tree with genetic programming", description=__doc__)
    parser.add_argument("--task", help="pickplace (default), bricks, or package.module:NAME of your own")
    parser.add_argument("--scenario", type=int, choices=(1, 2, 3), help="pickplace scenario (default 1)")
    parser.add_argument("--faults", help=f"fault level (pickplace: {', '.join(FAULT_LEVELS)}; default stoch3)")
    parser.add_argument("--pool", help="node pool (default: the scenario's)")
    parser.add_argument("--delta", type=non_negative_number, help="weight of the failure sum (default 0)")
    parser.add_argument("--generations", type=whole_number(1), help="generations (default 8000)")
    parser.add_argument("--population", type=whole_number(4, 100_000), help="population size (default 30)")
    parser.add_argument("--episode-budget", type=whole_number(1), help="stop after this many episodes")
    parser.add_argument("--seed", type=whole_number(0, MAX_SEED), help="seed (default 0)")
    parser.add_argument(
        "--target-fitness", type=float, metavar="X", help="stop at the first generation whose best fitness reaches X"
    )
    parser.add_argument(
        "--time-limit", type=duration, metavar="DURATION",
        help="stop evolving after this wall time (90s, 15m, 2h); the final choice still runs, polishing starts no "
        "round after it. The run then depends on the machine's speed",
    )
    parser.add_argument(
        "--confirm", metavar="TASK",
        help="also play the final candidates in TASK (mujoco: the physics simulator) and report the best that "
        "holds there: success no lower than in the state machine by more than 0.1, by no more than 0.05 if any does",
    )
    parser.add_argument(
        "--confirm-in-episodes", type=whole_number(1, 100_000), metavar="N",
        help="most episodes per candidate and level in the --confirm task, fewer once its "
             "95%% interval decides (default 60)",
    )
    parser.add_argument(
        "--via-model", action="store_true",
        help="learn for a detailed task (--task mujoco) without its hand-written state machine: fit a model from "
        "its episodes, learn in it, play the learned tree in the detailed task, fit again, until a tree holds "
        "(docs/model.md)",
    )
    parser.add_argument(
        "--model-budget", type=whole_number(220, 1_000_000), metavar="N",
        help="with --via-model: most detailed episodes in all, 200 exploratory and 20 a round (default 1000)",
    )
    parser.add_argument(
        "--model-target", type=share, metavar="X",
        help="with --via-model: the detailed success a tree must reach on its confirmation episodes to hold "
        "(default 1: all of them)",
    )
    add_worker_options(parser, "the run's episodes")
    parser.add_argument(
        "--preset",
        type=preset_name,
        metavar="{" + ",".join(OFFERED_PRESETS) + "}",
        help="search and parameters: default (evobt's best search of this version: racing, started from the "
        "planner's tree when the task declares preconditions and effects, its chosen tree polished by a local "
        "search), racing (the racing search from random trees only), paper (the paper's GP, Table I), "
        "authors-code (the paper's GP as in the authors' script); the presets of earlier versions are still read",
    )
    parser.add_argument(
        "--init",
        action="append",
        metavar="SOURCE",
        help="trees that join generation 0 (repeatable; random trees fill the rest): 'plan' (the planner's "
        "tree), a tree in text or JSON form, a file of trees (one a line), or a run folder (its last "
        "population, best first, as many as there is room for); config.toml records the trees, which "
        "replace those of --config",
    )
    parser.add_argument("--config", type=Path, help="a TOML configuration (flags override it)")
    parser.add_argument("--out", type=Path, help="run folder (default runs/scenarioS-FAULTS-seedN or runs/TASK-...)")
    parser.add_argument("--resume", type=Path, metavar="DIR", help="continue the run in DIR")
    parser.add_argument("--engine", default="auto", help="evaluator (default auto)")
    parser.add_argument(
        "--checkpoint-every", type=whole_number(1), default=100, metavar="N", help="checkpoint every N generations"
    )
    parser.add_argument("--quiet", action="store_true", help="no progress bar, no summary")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    given = {name: getattr(args, name) for name in CONFIG_FLAGS if getattr(args, name) is not None}
    if args.time_limit is not None:
        given["time_limit_s"] = args.time_limit
    if args.confirm is not None:
        given["confirm_in"] = args.confirm
    if args.confirm_in_episodes is not None:
        given["confirm_in_episodes"] = args.confirm_in_episodes
    execution = worker_values(args)
    if args.via_model or (args.resume is not None and is_via_model_folder(args.resume)):
        return run_via_model(args, given)
    if args.model_budget is not None or args.model_target is not None:
        raise EvobtError("--model-budget and --model-target go with --via-model")
    if args.resume is not None:
        if given or args.config or args.out or args.init:
            raise EvobtError(
                "--resume continues a run as configured; give no other run options (--workers, --executor and "
                "--ray-address may change)"
            )
        result = resume(
            args.resume, engine=args.engine, quiet=args.quiet, checkpoint_generations=args.checkpoint_every,
            execution=execution,
        )
    else:
        values = load_config_file(args.config) if args.config else {}
        values.update(given)
        values.update(execution)
        if args.init:
            values.pop("initial_trees", None)  # --init replaces the trees of --config
        config = make_config(values)
        if args.init:
            config = with_overrides(config, initial_trees=tuple(initial_trees(args.init, config)))
        result = learn(
            config, args.out, engine=args.engine, quiet=args.quiet, checkpoint_generations=args.checkpoint_every,
            init_sources=args.init or (),
        )
    if not args.quiet:
        if result.interval is None:
            print(f"best fitness {result.best_fitness:.3f}: {result.best_text}")
        else:
            low, high = result.interval
            estimate = f"{result.best_fitness:.3f} [{low:.3f}, {high:.3f}] on unseen episodes"
            print(f"best fitness {estimate}: {result.best_text}")
        print(f"run folder: {result.folder}")
    sys.stdout.flush()
    return 0


def is_via_model_folder(path: Path) -> bool:
    return (Path(path) / "via_model.json").exists()


def run_via_model(args: argparse.Namespace, given: dict[str, object]) -> int:
    """``--via-model``: the fit, learn and confirm loop of :mod:`evobt.fitting.loop`."""
    from evobt.fitting.loop import via_model, via_model_config, via_model_config_of

    if args.resume is not None:
        if given or args.config or args.out or args.init:
            raise EvobtError("--resume continues a --via-model run as configured; give no other run options")
        config, out = via_model_config_of(args.resume), args.resume
    else:
        if args.config or args.init or args.confirm or args.confirm_in_episodes:
            raise EvobtError("--via-model takes no --config, --init or --confirm: it confirms in its --task itself")
        name = f"via-model-{args.task or 'pickplace'}-{args.faults or 'default'}-{args.seed or 0}"
        out = args.out or Path("runs") / name
        config = via_model_config(given, args.workers, args.model_budget, args.model_target)
    result = via_model(config, out, quiet=args.quiet)
    if not args.quiet:
        verdict = "holds" if result.holds else "does not hold"
        print(f"{result.tree}: success {result.detailed_success:.2f} in {config.task!r} ({verdict}), "
              f"{len(result.rounds)} round(s), {result.detailed_episodes} detailed episodes, {result.wall_s:.0f} s")
        print(f"run folder: {result.folder}")
    return 0
