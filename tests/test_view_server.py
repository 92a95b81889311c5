"""``evobt view``'s server: its JSON, the files it serves and refuses, bad input."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import urllib.error
import urllib.request
from collections.abc import Iterator
from pathlib import Path

import pytest

from evobt.view.pages import text_tokens, tree_nodes, xml_nodes
from evobt.view.server import ViewServer, safe_path
from view_fixtures import HOSTILE_TREE, log_rows, make_runs


@pytest.fixture(scope="module")
def root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("view-runs")
    make_runs(folder)
    return folder / "."


@pytest.fixture(scope="module")
def server(root: Path) -> Iterator[str]:
    served = root / "served"
    if not served.exists():
        served.symlink_to(root, target_is_directory=True)  # not followed when finding folders
    outside = root.parent / f"{root.name}-outside.txt"
    outside.write_text("outside")
    link = root / "paper" / "out-link.txt"
    if not link.exists():
        link.symlink_to(outside)
    view = ViewServer(root, port=0)
    view.serve_in_thread()
    yield view.url
    view.shutdown()
    view.server_close()


def get(url: str) -> tuple[int, bytes]:
    try:
        with urllib.request.urlopen(url, timeout=30) as reply:
            return reply.status, reply.read()
    except urllib.error.HTTPError as error:
        return error.code, error.read()


def test_the_runs_are_listed_with_what_they_found_and_a_broken_one_with_a_notice(server: str, root: Path) -> None:
    status, body = get(server + "api/runs")
    data = json.loads(body)
    rows = {row["path"]: row for row in data["runs"] if not row["path"].startswith("experiments/")}
    assert status == 200 and data["experiments"] == ["experiments/faults"]
    assert set(rows) == {"paper/stoch3-1", "paper/stoch3-2", "chores/dishes-1", "odd/hostile", "odd/broken"}
    final = json.loads((root / "paper" / "stoch3-1" / "final.json").read_text())
    assert rows["paper/stoch3-1"]["success"] == final["success_rate"] and rows["paper/stoch3-1"]["status"] == "finished"
    assert rows["chores/dishes-1"]["task"] == "dishes"
    assert rows["odd/broken"]["notice"].startswith("cannot read this run: meta.json is not JSON")


def test_a_run_page_has_every_row_of_its_log_and_leaves_out_a_line_being_written(server: str, root: Path) -> None:
    page = json.loads(get(server + "api/run?path=paper/stoch3-1")[1])
    assert len(page["curve"]["episodes"]) == page["rows"] == log_rows(root / "paper" / "stoch3-1")
    assert page["tree"]["text"] == json.loads((root / "paper" / "stoch3-1" / "final.json").read_text())["text"]
    broken = json.loads(get(server + "api/run?path=odd/broken")[1])
    assert broken["rows"] == log_rows(root / "odd" / "broken") and broken["notices"]
    later = json.loads(get(server + f"api/run?path=paper/stoch3-1&since={page['rows'] - 3}")[1])
    assert later["curve"]["episodes"] == page["curve"]["episodes"][-3:]


@pytest.mark.parametrize("path", [
    "files/../../etc/passwd", "files/%2e%2e/%2e%2e/etc/passwd", "files/..%2f..%2fetc%2fpasswd", "files//etc/passwd",
    "files/%2fetc%2fpasswd", "files/paper/out-link.txt", "files/paper%00/log.csv", "files/paper/..\\..\\x",
    "api/run?path=..", "api/run?path=/etc", "api/run?path=%2e%2e", "static/../../README.md", "nothing",
])
def test_only_files_under_the_folder_are_served(server: str, path: str) -> None:
    status, body = get(server + path)
    assert status == 404 and b"outside" not in body and b"root:" not in body


def test_a_run_folder_file_is_served_as_text_never_as_a_page(server: str) -> None:
    with urllib.request.urlopen(server + "files/odd/hostile/history.tsv", timeout=30) as reply:
        assert reply.headers["Content-Type"].startswith("text/plain") and HOSTILE_TREE.encode() in reply.read()
        assert reply.headers["X-Content-Type-Options"] == "nosniff"


def test_a_trace_plays_the_runs_own_task_and_refuses_a_module_of_the_requests_choosing(server: str) -> None:
    status, body = get(server + "api/trace?run=chores/dishes-1&episode=2&seed=5")
    trace = json.loads(body)
    assert status == 200 and trace["faults"] == "noisy" and trace["episode"] == 2 and trace["plays"][0]["ticks"]
    status, body = get(server + "api/trace?task=os:system&tree=a")
    assert status == 400 and "unknown task" in json.loads(body)["error"]
    status, body = get(server + "api/trace?tree=s(+nonsense+)&episode=1")
    assert status == 400 and json.loads(body)["error"]
    status, body = get(server + "api/trace?tree=localise&episode=-4")
    assert status == 400


def test_a_hostile_xml_is_refused_in_one_line(server: str) -> None:
    request = urllib.request.Request(server + "api/open/xml", method="POST", data=(
        b'<?xml version="1.0"?><!DOCTYPE r [<!ENTITY a "aaaa">]><root><BehaviorTree>&a;</BehaviorTree></root>'))
    with pytest.raises(urllib.error.HTTPError) as caught:
        urllib.request.urlopen(request, timeout=30)
    assert caught.value.code == 400 and "refused" in json.loads(caught.value.read())["error"]


def test_tree_nodes_come_in_prefix_order_with_parents_and_leaf_positions() -> None:
    nodes = tree_nodes(text_tokens("f( a? s( b c ) )"))
    assert [(node["parent"], node["kind"], node.get("leaf")) for node in nodes] == [
        (-1, "fallback", None), (0, "condition", 0), (0, "sequence", None), (2, "action", 1), (2, "action", 2)]
    for bad in ("s( a", "a )", "a b", ""):
        with pytest.raises(Exception, match="not a well-formed tree"):
            text_tokens(bad)
    xml = '<root BTCPP_format="4"><BehaviorTree ID="t"><Sequence _uid="1"><Check name="a?" _uid="2"/>' \
          '<Act name="b" _uid="3"/></Sequence></BehaviorTree></root>'
    xml_tree, uids = xml_nodes(xml)
    assert [node["label"] for node in xml_tree] == ["Sequence", "a?", "b"] and uids == {1: 0, 2: 1, 3: 2}


def test_safe_path_keeps_to_the_folder(tmp_path: Path) -> None:
    (tmp_path / "a").mkdir()
    assert safe_path(tmp_path, "a") == (tmp_path / "a").resolve()
    assert safe_path(tmp_path, "a/../..") is None and safe_path(tmp_path, "/etc") is None
    assert safe_path(tmp_path, "") is None and safe_path(tmp_path, "a\x00") is None


def test_the_command_refuses_a_folder_that_is_not_one_and_warns_off_loopback(tmp_path: Path) -> None:
    result = subprocess.run([sys.executable, "-m", "evobt", "view", str(tmp_path / "none"), "--no-open"],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2 and result.stderr.strip().splitlines() == [
        f"error: {tmp_path / 'none'} is not a folder"]
    process = subprocess.Popen([sys.executable, "-m", "evobt", "view", str(tmp_path), "--no-open", "--port", "0",
                                "--host", "0.0.0.0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        assert process.stdout is not None and process.stderr is not None
        assert "http://0.0.0.0:" in process.stdout.readline()
        assert process.stderr.readline().startswith("warning: serving on 0.0.0.0")
    finally:
        process.terminate()
        process.wait(timeout=30)
