"""``evobt show``: a tree as an indented unicode tree (→ Sequence, ? Fallback)."""

from __future__ import annotations

import argparse
import sys

from evobt.cli.tree_source import add_tree_source, tree_from_args
from evobt.export.terminal import render_terminal


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("show", help="print a tree as an indented tree", description=__doc__)
    add_tree_source(parser)
    parser.add_argument("--ascii", action="store_true", help="ASCII branches and '->' instead of unicode")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    tree = tree_from_args(args)
    encoding = (getattr(sys.stdout, "encoding", None) or "").lower()
    ascii_only = args.ascii or not encoding.startswith("utf")
    sys.stdout.write(render_terminal(tree, ascii_only=ascii_only))
    return 0
