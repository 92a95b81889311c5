"""The ``evobt`` command. Each sub-command lives in a module of this package.

A command line imports only the module of its own sub-command (and what that module
uses), so that ``evobt learn`` does not pay for the imports of ``evobt experiment`` or
``evobt transfer``. ``evobt --version``, ``evobt --help`` and a usage mistake before any
sub-command import none of them: :data:`COMMANDS` holds each sub-command's one-line help
(a test checks it against the help each module registers).
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from evobt.errors import EvobtError
from evobt.version import __version__

COMMANDS = {
    "evaluate": "score trees",
    "learn": "learn a tree with genetic programming",
    "plan": "plan a tree from preconditions and effects",
    "trace": "play one episode tick by tick and show why it ends",
    "experiment": "run one of the paper's experiments",
    "bench": "measure evaluation and learning speed",
    "export": "write a tree for other tools",
    "import": "read a BehaviorTree.CPP XML tree",
    "show": "print a tree as an indented tree",
    "transfer": "run a tree in a physics simulator and compare with the state machine",
    "model": "fit a task's cheap model from its detailed episodes, and check it",
    "view": "see runs, trees and episodes in a browser",
    "report": "write the pages of runs and experiments as one HTML file",
}
"""Sub-command -> its one-line help, in the order ``evobt --help`` lists them."""


def module_name(command: str) -> str:
    """The module of a sub-command (``import`` is a keyword: its module is ``import_``)."""
    return f"evobt.cli.{command}_" if command == "import" else f"evobt.cli.{command}"


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one ``error:`` line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {message} (see '{self.prog} --help')\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of sub-command ``command`` if it is one (its module imported), else the
    list of every sub-command with its help line, none of their modules imported."""
    parser = OneLineParser(prog="evobt", description="Learn behavior trees with genetic programming.")
    parser.add_argument("--version", action="version", version=f"evobt {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    commands.required = True
    if command in COMMANDS:
        importlib.import_module(module_name(command)).register(commands)
    else:
        for name, line in COMMANDS.items():
            commands.add_parser(name, help=line)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(next((word for word in words if not word.startswith("-")), None))
    args = parser.parse_args(words)
    try:
        return int(args.run(args) or 0)
    except EvobtError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
