"""Hostile or broken XML given to ``evobt import``: one ``error:`` line, exit code 2.

Each case runs the real command in a subprocess, so a traceback, a hang or a leak of a
local file would show.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from evobt.export.btcpp import to_btcpp_xml
from evobt.export.btcpp_import import MAX_XML_BYTES

GOOD = to_btcpp_xml(("s(", "tuck", "move_pick0", ")"))

BILLION_LAUGHS = """<?xml version="1.0"?>
<!DOCTYPE lolz [
 <!ENTITY lol "lol">
 <!ENTITY lol2 "&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;&lol;">
 <!ENTITY lol3 "&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;&lol2;">
 <!ENTITY lol4 "&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;&lol3;">
 <!ENTITY lol9 "&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;&lol4;">
]>
<root BTCPP_format="4"><BehaviorTree ID="T"><Tuck name="&lol9;"/></BehaviorTree></root>
"""
EXTERNAL_ENTITY = """<?xml version="1.0"?>
<!DOCTYPE root [<!ENTITY secret SYSTEM "file:///etc/passwd">]>
<root BTCPP_format="4"><BehaviorTree ID="T"><Tuck name="&secret;"/></BehaviorTree></root>
"""
EXTERNAL_DTD = """<?xml version="1.0"?>
<!DOCTYPE root SYSTEM "http://example.invalid/bt.dtd">
<root BTCPP_format="4"><BehaviorTree ID="T"><Tuck/></BehaviorTree></root>
"""
PARAMETER_ENTITY = """<?xml version="1.0"?>
<!DOCTYPE root [<!ENTITY % remote SYSTEM "http://example.invalid/x.dtd"> %remote;]>
<root/>
"""


def _deep(levels: int) -> str:
    opening = "".join("<ReactiveSequence>" if k % 2 == 0 else "<ReactiveFallback>" for k in range(levels))
    closing = "".join("</ReactiveSequence>" if k % 2 == 0 else "</ReactiveFallback>" for k in reversed(range(levels)))
    return f'<root BTCPP_format="4"><BehaviorTree ID="T">{opening}<Tuck/>{closing}</BehaviorTree></root>'


CASES = {
    "billion laughs": (BILLION_LAUGHS, "document type declaration"),
    "external entity": (EXTERNAL_ENTITY, "document type declaration"),
    "external DTD": (EXTERNAL_DTD, "document type declaration"),
    "parameter entity": (PARAMETER_ENTITY, "document type declaration"),
    "absurd nesting": (_deep(100_000), "nests elements deeper than"),
    "unknown node ID": (GOOD.replace("<MovePick0 ", "<MovePik0 "),
                        "unknown node ID 'MovePik0' at /0/1; did you mean 'MovePick0'?"),
    "main tree not there": (GOOD.replace('main_tree_to_execute="MainTree"', 'main_tree_to_execute="Other"'),
                            "tree ID 'Other' is not in the XML"),
    "tree without ID": ('<root BTCPP_format="4"><BehaviorTree><Tuck/></BehaviorTree></root>', "has no ID"),
    "no tree": ('<root BTCPP_format="4"><TreeNodesModel/></root>', "no <BehaviorTree>"),
    "several trees, none main": ('<root><BehaviorTree ID="A"><Tuck/></BehaviorTree>'
                                 '<BehaviorTree ID="B"><Tuck/></BehaviorTree></root>', "names no main tree"),
    "not XML": ("f( tuck )", "not well-formed XML"),
    "truncated": (GOOD[: len(GOOD) // 2], "not well-formed XML"),
    "undefined entity": ('<root><BehaviorTree ID="T"><Tuck name="&x;"/></BehaviorTree></root>', "undefined entity"),
    "empty file": ("", "not well-formed XML"),
    "wrong root": ('<tree><BehaviorTree ID="T"><Tuck/></BehaviorTree></tree>', "not <root>"),
    "format 3": ('<root BTCPP_format="3"><BehaviorTree ID="T"><Tuck/></BehaviorTree></root>', "format 4"),
    "memory sequence": (GOOD.replace("ReactiveSequence", "Sequence"), "not reactive"),
    "childless control": ('<root><BehaviorTree ID="T"><ReactiveFallback/></BehaviorTree></root>', "has no children"),
    "leaf with children": ('<root><BehaviorTree ID="T"><Tuck><Pick/></Tuck></BehaviorTree></root>',
                           "has child elements"),
    "two top nodes": ('<root><BehaviorTree ID="T"><Tuck/><Pick/></BehaviorTree></root>', "exactly one node"),
    "action as condition": ('<root><BehaviorTree ID="T"><Condition ID="Tuck"/></BehaviorTree></root>', "is an action"),
    "subtree": ('<root><BehaviorTree ID="T"><SubTree ID="U"/></BehaviorTree></root>', "unknown node ID 'SubTree'"),
}  # fmt: skip


def run_import(path: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "evobt", "import", str(path), *extra],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def assert_one_line_error(done: subprocess.CompletedProcess[str], expected: str) -> None:
    assert done.returncode == 2, done.stderr
    assert done.stdout == ""
    lines = done.stderr.splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith("error: ")
    assert expected in lines[0]


@pytest.mark.parametrize("case", list(CASES))
def test_hostile_or_broken_xml_is_one_error_line(case: str, tmp_path: Path) -> None:
    text, expected = CASES[case]
    path = tmp_path / "tree.xml"
    path.write_text(text, encoding="utf-8")
    done = run_import(path)
    assert_one_line_error(done, expected)
    assert str(path) in done.stderr
    assert "root:" not in done.stderr  # nothing of /etc/passwd


def test_a_huge_file_is_refused_before_parsing(tmp_path: Path) -> None:
    path = tmp_path / "huge.xml"
    with path.open("w", encoding="utf-8") as handle:
        handle.write('<root BTCPP_format="4"><BehaviorTree ID="T"><Tuck/></BehaviorTree>')
        handle.write("<!--" + " " * (MAX_XML_BYTES + 10) + "-->")
        handle.write("</root>")
    assert_one_line_error(run_import(path), "larger than 16 MiB")


def test_binary_garbage_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "garbage.xml"
    path.write_bytes(bytes(range(256)) * 4)
    assert_one_line_error(run_import(path), "XML")


def test_a_tree_id_that_is_not_there_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "tree.xml"
    path.write_text(GOOD, encoding="utf-8")
    expected = "tree ID 'Missing' is not in the XML (it has: MainTree)"
    assert_one_line_error(run_import(path, "--tree-id", "Missing"), expected)


def test_a_missing_file_is_one_error_line(tmp_path: Path) -> None:
    assert_one_line_error(run_import(tmp_path / "none.xml"), "cannot read")
