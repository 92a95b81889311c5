"""``evobt export``: a tree as BehaviorTree.CPP XML, py_trees code, DOT, SVG or PNG.

The format is ``--format`` or else the suffix of ``-o`` (.xml, .py, .dot/.gv, .svg,
.png). Text formats go to stdout without ``-o``; PNG needs ``-o``. SVG and PNG use
Graphviz when it is installed and evobt's own layout otherwise.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evobt.cli.tree_source import add_tree_source, tree_from_args
from evobt.errors import EvobtError
from evobt.export.btcpp import DEFAULT_TREE_ID, to_btcpp_xml
from evobt.export.dot import to_dot
from evobt.export.picture import RENDERERS, png_bytes, svg_bytes
from evobt.export.pytrees_source import to_pytrees_source
from evobt.genome.tokens import Tree

FORMATS = ("btcpp", "pytrees", "dot", "svg", "png")
SUFFIXES = {".xml": "btcpp", ".py": "pytrees", ".dot": "dot", ".gv": "dot", ".svg": "svg", ".png": "png"}


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("export", help="write a tree for other tools", description=__doc__)
    add_tree_source(parser)
    parser.add_argument("--format", choices=FORMATS, help="output format (default: from the -o suffix)")
    parser.add_argument("-o", "--output", metavar="FILE", help="where to write (default: stdout, not for png)")
    parser.add_argument("--tree-id", default=DEFAULT_TREE_ID, help=f"btcpp: the BehaviorTree ID ({DEFAULT_TREE_ID})")
    parser.add_argument("--renderer", choices=RENDERERS, default="auto", help="svg/png: graphviz, python or auto")
    parser.set_defaults(run=run)


def _format(args: argparse.Namespace) -> str:
    if args.format:
        return args.format
    if args.output:
        suffix = Path(args.output).suffix.lower()
        if suffix in SUFFIXES:
            return SUFFIXES[suffix]
    raise EvobtError(f"give --format ({', '.join(FORMATS)}) or an -o FILE ending in {', '.join(SUFFIXES)}")


def _render(tree: Tree, output_format: str, args: argparse.Namespace) -> bytes:
    if output_format == "btcpp":
        return to_btcpp_xml(tree, tree_id=args.tree_id).encode("utf-8")
    if output_format == "pytrees":
        return to_pytrees_source(tree).encode("utf-8")
    if output_format == "dot":
        return to_dot(tree).encode("utf-8")
    if output_format == "svg":
        return svg_bytes(tree, args.renderer)
    return png_bytes(tree, args.renderer)


def run(args: argparse.Namespace) -> int:
    output_format = _format(args)
    if output_format == "png" and not args.output:
        raise EvobtError("PNG is binary: give -o FILE")
    tree = tree_from_args(args)
    data = _render(tree, output_format, args)
    if not args.output or args.output == "-":
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
        return 0
    try:
        Path(args.output).write_bytes(data)
    except OSError as exc:
        raise EvobtError(f"cannot write {args.output}: {exc.strerror or exc}") from None
    return 0
