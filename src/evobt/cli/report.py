"""``evobt report --html DIR -o report.html``: the pages of ``evobt view`` as one file.

The file works offline: its script, styles, charting library and data are all in it, so
it can be shared or attached to a paper. Episodes are played by ``evobt view`` only.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from evobt.errors import EvobtError


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("report", help="write the pages of runs and experiments as one HTML file",
                                 description=__doc__)
    parser.add_argument("--html", required=True, metavar="DIR", help="folder of run and experiment folders")
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="the HTML file to write")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from evobt.learn.files import atomic_write_text
    from evobt.view.report import report_html

    root = Path(args.html)
    if not root.is_dir():
        raise EvobtError(f"{root} is not a folder")
    output = Path(args.output)
    if not output.parent.resolve().is_dir():
        raise EvobtError(f"cannot write {output}: no such directory")
    text = report_html(root)
    try:
        atomic_write_text(output, text)
    except OSError as exc:
        raise EvobtError(f"cannot write {output}: {exc.strerror or exc}") from None
    print(f"wrote {output} ({len(text.encode('utf-8')) // 1024} KB)")
    return 0
