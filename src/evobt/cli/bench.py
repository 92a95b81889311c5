"""``evobt bench``: episodes/s of each evaluator, a whole evaluate process, and a learning run."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

from evobt.bench.report import text_table, write_markdown
from evobt.bench.run import Plan, run_benchmark
from evobt.cli.options import whole_number

DEFAULT_OUTPUT = Path("benchmarks/results.md")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("bench", help="measure evaluation and learning speed", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="smaller sizes: well under a minute")
    parser.add_argument("--trees", type=whole_number(1, 100_000), help="random trees (default 1000, quick 200)")
    parser.add_argument("--generations", type=whole_number(1, 1_000_000), help="learning generations")
    parser.add_argument("--engine-episodes", type=whole_number(1, 10_000_000),
                        help="episodes per case of the Python task engine rows (default 2000, quick 400)")
    parser.add_argument("--output", type=Path, default=DEFAULT_OUTPUT, help=f"results file (default {DEFAULT_OUTPUT})")
    parser.set_defaults(run=run)


def _plan(args: argparse.Namespace) -> Plan:
    plan = Plan.quick() if args.quick else Plan()
    sizes = {}
    if args.trees is not None:
        sizes["trees"] = args.trees
    if args.generations is not None:
        sizes["generations"] = args.generations
    if args.engine_episodes is not None:
        sizes["python_engine_episodes"] = args.engine_episodes
    return dataclasses.replace(plan, **sizes)


def _command(args: argparse.Namespace) -> str:
    words = ["evobt", "bench"]
    if args.quick:
        words.append("--quick")
    if args.trees is not None:
        words += ["--trees", str(args.trees)]
    if args.generations is not None:
        words += ["--generations", str(args.generations)]
    if args.engine_episodes is not None:
        words += ["--engine-episodes", str(args.engine_episodes)]
    return " ".join(words)


def run(args: argparse.Namespace) -> int:
    plan = _plan(args)
    results = run_benchmark(plan, progress=lambda step: print(f"measuring {step} ...", file=sys.stderr, flush=True))
    print(text_table(results))
    write_markdown(results, _command(args), args.output)
    print(f"written {args.output}")
    return 0
