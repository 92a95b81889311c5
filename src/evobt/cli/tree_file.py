"""Files of trees, one a line (text or JSON form), as ``evaluate --input`` and ``learn --init`` read them."""

from __future__ import annotations

from pathlib import Path

from evobt.errors import EvobtError

MAX_INPUT_BYTES = 64 * 1024 * 1024


def read_tree_lines(path: Path) -> list[tuple[str, str]]:
    """(where, text) of each non-blank line, ``where`` being ``path:line: ``; '#' starts a comment line."""
    try:
        if path.stat().st_size > MAX_INPUT_BYTES:
            raise EvobtError(f"{path}: larger than {MAX_INPUT_BYTES // 2**20} MiB")
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise EvobtError(f"{path}: not UTF-8 text") from None
    except OSError as exc:
        raise EvobtError(f"cannot read {path}: {exc.strerror or exc}") from None
    lines = []
    for number, line in enumerate(text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            lines.append((f"{path}:{number}: ", line))
    if not lines:
        raise EvobtError(f"{path}: no trees in the file")
    return lines
