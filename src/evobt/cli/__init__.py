"""The ``evobt`` command. Each sub-command lives in a module of this package.

A command line imports only the module of its own sub-command (and what that module
uses), so that ``evobt learn`` does not pay for the imports of ``evobt experiment`` or
``evobt transfer``; help and usage errors without a known sub-command load them all.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import NoReturn

from evobt import __version__
from evobt.errors import EvobtError

COMMAND_MODULES = (
    "evaluate", "learn", "plan", "trace", "experiment", "bench", "export", "import_", "show", "transfer",
)


class OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage mistake is one ``error:`` line and exit code 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"error: {message} (see '{self.prog} --help')\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser of sub-command ``command`` alone if it is one, else of every sub-command."""
    parser = OneLineParser(prog="evobt", description="Learn behavior trees with genetic programming.")
    parser.add_argument("--version", action="version", version=f"evobt {__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    commands.required = True
    modules = [name for name in COMMAND_MODULES if name.rstrip("_") == command] or COMMAND_MODULES
    for name in modules:
        module = importlib.import_module(f"evobt.cli.{name}")
        module.register(commands)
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
