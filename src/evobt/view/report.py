"""``evobt report --html``: the pages of ``evobt view`` as one file that works offline.

The file holds the page's script, its styles and the charting library, and the JSON of
every page of the folder's runs and experiments, which the script reads instead of
asking a server. Episodes are not in it (they are played on request); the films and the
experiments' figures are, as data URLs, within :data:`MAX_EMBEDDED_BYTES`.
"""

from __future__ import annotations

import base64
from pathlib import Path

from evobt.view.folders import find_folders
from evobt.view.pages import experiment_page, run_page, runs_page
from evobt.view.server import json_bytes, static_bytes

MAX_EMBEDDED_BYTES = 30_000_000
IMAGE_TYPES = {".png": "image/png", ".gif": "image/gif"}


def report_html(root: Path) -> str:
    """The whole report of the folders under ``root``."""
    root = root.resolve()
    found = find_folders(root)
    pages: dict[str, object] = {"/api/runs": runs_page(root)}
    files: dict[str, str] = {}
    budget = MAX_EMBEDDED_BYTES
    for relative in found.runs:
        page = run_page(root, relative)
        page["pictures"] = []  # the page draws the curve and the tree itself
        for name in page["films"]:
            budget = _embed(root, f"{relative}/{name}" if relative != "." else name, files, budget)
        pages[f"/api/run?path={relative}"] = page
    for relative in found.experiments:
        page = experiment_page(root, relative)
        for name in page["figures"]:
            budget = _embed(root, f"{relative}/{name}" if relative != "." else name, files, budget)
        pages[f"/api/experiment?path={relative}"] = page
    data = json_bytes({"pages": pages, "files": files}).decode("utf-8")
    return _page(data)


def _embed(root: Path, relative: str, files: dict[str, str], budget: int) -> int:
    path = root / relative
    kind = IMAGE_TYPES.get(path.suffix)
    if kind is None or not path.is_file() or path.stat().st_size > budget:
        return budget
    data = path.read_bytes()
    files[relative] = f"data:{kind};base64,{base64.b64encode(data).decode('ascii')}"
    return budget - len(data)


def _script(text: str) -> str:
    """Code safe inside a <script> or <style> element: no '</' can close it early."""
    return text.replace("</", "<\\/")


def _data(text: str) -> str:
    """JSON safe inside a <script> element: every '<' written as an escape."""
    return text.replace("<", "\\u003c")


def _page(data: str) -> str:
    style = static_bytes("vendor/uPlot.min.css").decode("utf-8") + "\n" + static_bytes("style.css").decode("utf-8")
    body = static_bytes("index.html").decode("utf-8").split("<body>", 1)[1].split("<script", 1)[0]
    return (
        "<!doctype html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>evobt report</title>\n"
        f"<style>\n{_script(style)}\n</style>\n</head>\n<body>{body}"
        f"<script>window.EVOBT_DATA = {_data(data)};</script>\n"
        f"<script>\n{_script(static_bytes('vendor/uPlot.iife.min.js').decode('utf-8'))}\n</script>\n"
        f"<script>\n{_script(static_bytes('app.js').decode('utf-8'))}\n</script>\n</body>\n</html>\n"
    )
