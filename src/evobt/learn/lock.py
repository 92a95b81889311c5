"""One writer per folder: a run or experiment folder in use refuses a second writer at once.

The lock is ``fcntl.flock`` on ``FOLDER/.lock``, held while the writer works. The kernel
drops it when the holding process ends, however it ends (``kill -9`` included), so a
lock never outlives its process and never needs clearing by hand. The file says who
holds it (pid, host, command) for the refusal message, and is removed on release, so a
finished folder holds only its results. flock works on local file systems; on NFS it
depends on the server.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
import shlex
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from evobt.errors import EvobtError

LOCK_NAME = ".lock"
MAX_HOLDER_CHARS = 300


def holder_text() -> str:
    """Who this process is, as the refusal message of another writer names it."""
    program = Path(sys.argv[0] if sys.argv else "python")
    name = f"python -m {program.parent.name}" if program.name == "__main__.py" else program.name
    command = " ".join([name, *map(shlex.quote, sys.argv[1:])])
    return f"pid {os.getpid()} on {os.uname().nodename} ({command})"[:MAX_HOLDER_CHARS]


def _holder(descriptor: int) -> str:
    text = os.pread(descriptor, MAX_HOLDER_CHARS + 1, 0).decode("utf-8", "replace").strip()
    return text.splitlines()[0] if text else "another process"


def _acquire(path: Path) -> int:
    """A descriptor of ``path`` holding its lock, or an error naming the holder."""
    while True:
        try:
            descriptor = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError as exc:
            raise EvobtError(f"cannot create {path}: {exc.strerror or exc}") from None
        try:
            fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = _holder(descriptor)
            os.close(descriptor)
            raise EvobtError(f"{path.parent} is in use by {holder}; wait for it to end or stop it") from None
        except OSError as exc:
            os.close(descriptor)
            raise EvobtError(f"cannot lock {path}: {exc.strerror or exc}") from None
        try:
            current = os.path.samestat(os.fstat(descriptor), os.stat(path))
        except FileNotFoundError:
            current = False
        if current:
            return descriptor
        os.close(descriptor)  # the holder before us removed the file after we opened it: lock the new one


@contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold ``folder``'s lock for the ``with`` block (creating the folder if need be), or refuse at once."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise EvobtError(f"cannot create {folder}: {exc.strerror or exc}") from None
    path = folder / LOCK_NAME
    descriptor = _acquire(path)
    try:
        os.ftruncate(descriptor, 0)
        os.pwrite(descriptor, (holder_text() + "\n").encode("utf-8"), 0)
        yield
    finally:
        with contextlib.suppress(OSError):  # before the lock goes, so that no one locks a file about to vanish
            path.unlink()
        os.close(descriptor)
