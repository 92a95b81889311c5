"""``evobt view``: runs, trees and episodes in a browser, served from this machine.

DIR (default: the current folder) holds run folders, experiment folders or both, found
recursively; a run still learning updates on its page as it goes. The page is served on
127.0.0.1 only; ``--host`` serves another address, which anyone who reaches it can read.
"""

from __future__ import annotations

import argparse
import sys
import webbrowser
from pathlib import Path

from evobt.errors import EvobtError

LOOPBACK = ("127.0.0.1", "localhost", "::1")


def register(commands: argparse._SubParsersAction) -> None:
    parser = commands.add_parser("view", help="see runs, trees and episodes in a browser", description=__doc__)
    parser.add_argument("dir", nargs="?", default=".", help="folder of run and experiment folders (default: .)")
    parser.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free one)")
    parser.add_argument("--host", default="127.0.0.1",
                        help="address to serve on (default 127.0.0.1; another one is reachable from other machines)")
    parser.add_argument("--no-open", action="store_true", help="do not open the page in a browser")
    parser.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from evobt.view.server import ViewServer

    root = Path(args.dir)
    if not root.is_dir():
        raise EvobtError(f"{root} is not a folder")
    if not 0 <= args.port <= 65535:
        raise EvobtError(f"--port must be from 0 to 65535, not {args.port}")
    if args.host not in LOOPBACK:
        print(f"warning: serving on {args.host}: anyone who reaches this machine's port {args.port} can read {root}",
              file=sys.stderr)
    try:
        server = ViewServer(root, args.host, args.port)
    except OSError as exc:
        raise EvobtError(f"cannot serve on {args.host}:{args.port}: {exc.strerror or exc}") from None
    print(f"evobt view: {server.url} (Ctrl-C ends it)", flush=True)
    if not args.no_open:
        webbrowser.open(server.url)
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
    return 0
