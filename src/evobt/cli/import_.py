"""``evobt import``: the tokens of a BehaviorTree.CPP v4 XML tree.

The file is read defensively (no DTDs or entities, bounded size and depth, only the
node IDs of evobt's vocabulary); any problem is a one-line error and exit code 2.
"""

from __future__ import annotations

import argparse

from evobt.cli.tree_source import read_bytes
from evobt.errors import EvobtError
from evobt.export.btcpp_import import from_btcpp_xml
from evobt.genome.forms import tree_to_json, tree_to_text
from evobt.genome.rules import rule_violations
from evobt.tasks.pickplace.behaviors import VOCABULARY


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("import", help="read a BehaviorTree.CPP XML tree", description=__doc__)
    parser.add_argument("file", metavar="FILE", help="BehaviorTree.CPP v4 XML; - for stdin")
    parser.add_argument("--tree-id", help="the <BehaviorTree ID> to read (default: the main tree)")
    parser.add_argument("--json", action="store_true", help="print the JSON form instead of the text form")
    parser.add_argument("--check", action="store_true", help="also enforce the structural rules of learning")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    data = read_bytes(args.file)
    try:
        tree = from_btcpp_xml(data, tree_id=args.tree_id)
    except EvobtError as exc:
        raise EvobtError(f"{args.file}: {exc}") from None
    if args.check:
        problems = rule_violations(tree, VOCABULARY)
        if problems:
            raise EvobtError(f"{args.file}: {problems[0]}")
    print(tree_to_json(tree) if args.json else tree_to_text(tree))
    return 0
