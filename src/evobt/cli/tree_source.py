"""Where ``export`` and ``show`` read their one tree from: TREE or ``--input FILE``.

TREE is a tree in text or JSON form, or a run folder (its reported tree, ``best.json``).
A file holds one tree in text form (over any number of lines, ``#`` starts a comment
line), in JSON form, or as BehaviorTree.CPP XML (recognised by its leading ``<``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from evobt.cli.run_tree import tree_text
from evobt.errors import EvobtError
from evobt.export.btcpp_import import MAX_XML_BYTES, from_btcpp_xml
from evobt.genome.forms import read_tree
from evobt.genome.tokens import Tree
from evobt.tasks.pickplace.behaviors import VOCABULARY


def add_tree_source(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("tree", nargs="?", help="a tree, in text or JSON form, or a run folder (its best tree)")
    parser.add_argument("--input", metavar="FILE", help="a file with one tree (text, JSON or BT.CPP XML); - for stdin")


def read_bytes(name: str, limit: int = MAX_XML_BYTES) -> bytes:
    """The bytes of file ``name`` (``-`` is stdin), refusing more than ``limit``."""
    try:
        if name == "-":
            data = sys.stdin.buffer.read(limit + 1)
        else:
            with Path(name).open("rb") as handle:
                data = handle.read(limit + 1)
    except OSError as exc:
        raise EvobtError(f"cannot read {name}: {exc.strerror or exc}") from None
    if len(data) > limit:
        raise EvobtError(f"{name}: larger than {limit // 2**20} MiB")
    return data


def parse_tree_file(name: str, data: bytes) -> Tree:
    try:
        if data.lstrip().startswith(b"<"):
            return from_btcpp_xml(data)
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise EvobtError("not UTF-8 text") from None
        lines = [line for line in text.splitlines() if not line.lstrip().startswith("#")]
        if not "".join(lines).strip():
            raise EvobtError("no tree in the file")
        return read_tree("\n".join(lines), VOCABULARY)
    except EvobtError as exc:
        raise EvobtError(f"{name}: {exc}") from None


def tree_from_args(args: argparse.Namespace) -> Tree:
    if (args.tree is None) == (args.input is None):
        raise EvobtError("give either a TREE or --input FILE")
    if args.tree is not None:
        return read_tree(tree_text(args.tree), VOCABULARY)
    return parse_tree_file(args.input, read_bytes(args.input))
