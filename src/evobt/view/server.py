"""The local server of ``evobt view``: the page, its JSON, and the files under DIR.

The standard library's threading HTTP server serves it: a page for one person on one
machine needs no framework, and nothing more has to be installed. It binds 127.0.0.1
unless told otherwise. Only files under DIR are served: a path with ``..``, an absolute
path, a NUL, or one whose real path (symlinks followed) leaves DIR gets 404, whatever
its encoding. A trace plays only a built-in task, or the task a run folder under DIR
names, so a request cannot make the server import a module of its choosing.
"""

from __future__ import annotations

import json
import math
import mimetypes
import posixpath
import threading
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from pathlib import Path
from typing import Any
from urllib.parse import parse_qs, unquote, urlsplit

from evobt.errors import EvobtError
from evobt.tasks.base import Task
from evobt.tasks.registry import BUILT_IN, load_task
from evobt.view.folders import MAX_FILE_BYTES, read_config
from evobt.view.pages import btlog_page, experiment_page, run_page, runs_page, trace_page, xml_page

STATIC_FILES = {
    "index.html": "text/html; charset=utf-8",
    "app.js": "text/javascript; charset=utf-8",
    "style.css": "text/css; charset=utf-8",
    "vendor/uPlot.iife.min.js": "text/javascript; charset=utf-8",
    "vendor/uPlot.min.css": "text/css; charset=utf-8",
}
MAX_UPLOAD_BYTES = 20_000_000


def json_bytes(data: Any) -> bytes:
    """JSON of a page; a value that is not a finite number (a fitness of -inf) becomes null."""
    return json.dumps(finite(data), allow_nan=False, default=str).encode("utf-8")


def finite(data: Any) -> Any:
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {key: finite(value) for key, value in data.items()}
    if isinstance(data, (list, tuple)):
        return [finite(value) for value in data]
    return data


def static_bytes(name: str) -> bytes:
    return resources.files("evobt.view").joinpath("static", *name.split("/")).read_bytes()


def safe_path(root: Path, relative: str) -> Path | None:
    """``relative`` (already percent-decoded) under ``root``, or None if it would leave it."""
    if not relative or "\x00" in relative or "\\" in relative:
        return None
    if relative.startswith("/") or posixpath.isabs(relative):
        return None
    parts = relative.split("/")
    if any(part in ("..",) for part in parts):
        return None
    top = root.resolve()
    try:
        target = (top / relative).resolve()
    except (OSError, RuntimeError):
        return None
    if target != top and top not in target.parents:
        return None
    return target


def _relative_folder(root: Path, relative: str) -> str | None:
    """A folder given by the page, as a path relative to ``root`` (``.`` for root itself), or None."""
    if relative in ("", "."):
        return "."
    target = safe_path(root, relative)
    if target is None or not target.is_dir():
        return None
    return target.relative_to(root.resolve()).as_posix()


class ViewServer(ThreadingHTTPServer):
    daemon_threads = True

    def __init__(self, root: Path, host: str = "127.0.0.1", port: int = 0) -> None:
        self.root = root.resolve()
        super().__init__((host, port), _Handler)

    @property
    def url(self) -> str:
        host, port = self.server_address[:2]
        shown = host if ":" not in str(host) else f"[{host}]"
        return f"http://{shown}:{port}/"

    def serve_in_thread(self) -> threading.Thread:
        thread = threading.Thread(target=self.serve_forever, daemon=True)
        thread.start()
        return thread


class _Handler(BaseHTTPRequestHandler):
    server: ViewServer
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args: Any) -> None:  # noqa: A002 - the base class's name
        pass

    # ----- replies -----

    def _send(self, status: int, body: bytes, content_type: str) -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.send_header("Content-Security-Policy", "default-src 'self'; img-src 'self' data:; "
                                                    "style-src 'self' 'unsafe-inline'; object-src 'none'")
        self.end_headers()
        self.wfile.write(body)

    def _json(self, data: Any, status: int = HTTPStatus.OK) -> None:
        self._send(status, json_bytes(data), "application/json")

    def _error(self, status: int, message: str) -> None:
        self._json({"error": message}, status)

    def _not_found(self) -> None:
        self._error(HTTPStatus.NOT_FOUND, "not found")

    # ----- requests -----

    def do_GET(self) -> None:  # noqa: N802 - the base class's name
        url = urlsplit(self.path)
        query = {name: values[-1] for name, values in parse_qs(url.query).items()}
        path = unquote(url.path)
        try:
            if path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, static_bytes("index.html"), STATIC_FILES["index.html"])
            elif path.startswith("/static/") and path[len("/static/"):] in STATIC_FILES:
                name = path[len("/static/"):]
                self._send(HTTPStatus.OK, static_bytes(name), STATIC_FILES[name])
            elif path.startswith("/files/"):
                self._file(path[len("/files/"):])
            elif path == "/api/runs":
                self._json(runs_page(self.server.root))
            elif path == "/api/run":
                self._folder_page(query, lambda relative: run_page(self.server.root, relative,
                                                                   _count(query.get("since", "0"))))
            elif path == "/api/experiment":
                self._folder_page(query, lambda relative: experiment_page(self.server.root, relative))
            elif path == "/api/trace":
                self._trace(query)
            else:
                self._not_found()
        except EvobtError as exc:
            self._error(HTTPStatus.BAD_REQUEST, str(exc))
        except (BrokenPipeError, ConnectionResetError):
            pass
        except Exception as exc:  # a folder in a state no reader foresaw: one line on the page, the server goes on
            self._error(HTTPStatus.INTERNAL_SERVER_ERROR, f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:300])

    def do_POST(self) -> None:  # noqa: N802 - the base class's name
        url = urlsplit(self.path)
        length = _count(self.headers.get("Content-Length", "0"))
        if length > MAX_UPLOAD_BYTES:
            self._error(HTTPStatus.REQUEST_ENTITY_TOO_LARGE, "the file is too large")
            return
        data = self.rfile.read(length)
        try:
            if url.path == "/api/open/btlog":
                self._json(btlog_page(data))
            elif url.path == "/api/open/xml":
                self._json(xml_page(data))
            else:
                self._not_found()
        except EvobtError as exc:
            self._error(HTTPStatus.BAD_REQUEST, str(exc))

    def _file(self, relative: str) -> None:
        target = safe_path(self.server.root, relative)
        if target is None or not target.is_file() or target.stat().st_size > MAX_FILE_BYTES:
            self._not_found()
            return
        content_type = mimetypes.guess_type(target.name)[0] or "application/octet-stream"
        if content_type.startswith("text/") or content_type in ("application/json", "image/svg+xml"):
            content_type = "text/plain; charset=utf-8"  # shown as text, never run as a page
        self._send(HTTPStatus.OK, target.read_bytes(), content_type)

    def _folder_page(self, query: dict[str, str], page: Any) -> None:
        relative = _relative_folder(self.server.root, query.get("path", ""))
        if relative is None:
            self._not_found()
            return
        self._json(page(relative))

    def _trace(self, query: dict[str, str]) -> None:
        root = self.server.root
        tree = query.get("tree", "")
        run = query.get("run", "")
        task = self._trace_task(query, run)
        if not tree and run:
            folder = _relative_folder(root, run)
            page = run_page(root, folder) if folder else None
            if not page or not page["tree"]:
                raise EvobtError("that run has no best tree yet")
            tree = page["tree"]["text"]
        if not tree:
            raise EvobtError("give a tree")
        faults = query.get("faults") or self._run_faults(run) or getattr(task, "default_faults", "") or "deterministic"
        if faults not in task.fault_levels:
            raise EvobtError(f"unknown fault level {faults!r}; known: {', '.join(task.fault_levels)}")
        self._json(trace_page(tree, task, faults, _count(query.get("seed", "0")), _count(query.get("episode", "0"))))

    def _run_faults(self, run: str) -> str:
        folder = _relative_folder(self.server.root, run) if run else None
        return str(read_config(self.server.root / folder).get("faults", "")) if folder else ""

    def _trace_task(self, query: dict[str, str], run: str) -> Task:
        """The task to play: the run's own (as its config.toml names it), or a built-in one."""
        scenario = query.get("scenario")
        options: dict[str, Any] = {"scenario": _count(scenario)} if scenario else {}
        name = query.get("task", "")
        if run and not name:
            folder = _relative_folder(self.server.root, run)
            if folder is None:
                raise EvobtError("no such run")
            config = read_config(self.server.root / folder)
            name = str(config.get("task", "pickplace"))
            if name == "pickplace" and "scenario" in config and not options:
                options = {"scenario": int(config["scenario"])}
        name = name or "pickplace"
        if name == "mujoco":
            raise EvobtError("episodes are replayed in the task's state machine; the mujoco task is not traced here")
        if name not in BUILT_IN and not run:
            raise EvobtError(f"unknown task {name!r}: a built-in task, or the task of a run under the folder")
        if name == "pickplace":
            from evobt.tasks.pickplace.task import PickPlaceTask

            return PickPlaceTask(options.get("scenario", 1), 0.0)
        return load_task(name, **options) if options else load_task(name)


def _count(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise EvobtError(f"not a whole number: {text[:40]!r}") from None
    if not 0 <= value < 2**63:
        raise EvobtError(f"out of range: {value}")
    return value
