"""``evobt export``, ``evobt import`` and ``evobt show`` as a user runs them."""

from __future__ import annotations

import json
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
from PIL import Image

from evobt.interop.agreement import REFERENCE_SOLUTIONS
from support import run_cli

FIG1_TEXT = REFERENCE_SOLUTIONS[0][0]
FIG1 = tuple(FIG1_TEXT.split())


def evobt(*args: str, stdin: str | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "evobt", *args], capture_output=True, text=True, input=stdin, timeout=120, check=False
    )


def ok(*args: str, stdin: str | None = None) -> str:
    done = evobt(*args, stdin=stdin)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    return done.stdout


def test_export_btcpp_then_import_gives_the_tokens_back(tmp_path: Path) -> None:
    xml = tmp_path / "tree.xml"
    ok("export", FIG1_TEXT, "--format", "btcpp", "-o", str(xml))
    assert ok("import", str(xml)) == FIG1_TEXT + "\n"
    assert json.loads(ok("import", str(xml), "--json")) == list(FIG1)


def test_import_reads_stdin_and_checks_the_learning_rules_on_request(tmp_path: Path) -> None:
    xml = ok("export", "s( tuck have_block? )", "--format", "btcpp")
    assert ok("import", "-", stdin=xml) == "s( tuck have_block? )\n"
    done = evobt("import", "-", "--check", stdin=xml)
    assert done.returncode == 2
    assert done.stderr == "error: -: token 2 'have_block?' is the last child of 's(' at 0\n"


@pytest.mark.parametrize(
    ("suffix", "check"),
    [
        (".xml", lambda data: ElementTree.fromstring(data).get("BTCPP_format") == "4"),
        (".dot", lambda data: data.startswith(b"digraph")),
        (".svg", lambda data: ElementTree.fromstring(data).tag.endswith("svg")),
        (".py", lambda data: b"def create_root(leaf):" in data),
        (".png", lambda data: data.startswith(b"\x89PNG")),
    ],
)
def test_the_format_follows_the_output_suffix(tmp_path: Path, suffix: str, check) -> None:
    path = tmp_path / f"tree{suffix}"
    ok("export", FIG1_TEXT, "-o", str(path))
    assert check(path.read_bytes())


def test_export_reads_a_tree_file_in_any_form(tmp_path: Path) -> None:
    text_file = tmp_path / "tree.txt"
    text_file.write_text("# the Fig. 1 tree\nf( task_done?\n s( localise up f( have_block? s( tuck move_pick0 ) )\n"
                         " down pick move_place place ) )\n", encoding="utf-8")  # fmt: skip
    json_file = tmp_path / "tree.json"
    json_file.write_text(json.dumps(list(FIG1)), encoding="utf-8")
    xml_file = tmp_path / "tree.xml"
    ok("export", FIG1_TEXT, "-o", str(xml_file))
    expected = ok("export", FIG1_TEXT, "--format", "dot")
    for source in (text_file, json_file, xml_file):
        assert ok("export", "--input", str(source), "--format", "dot") == expected


def test_the_png_of_the_cli_is_a_real_picture(tmp_path: Path) -> None:
    path = tmp_path / "tree.png"
    ok("export", FIG1_TEXT, "--format", "png", "-o", str(path))
    image = Image.open(path)
    assert image.size[0] > 400
    assert len(image.convert("RGB").getcolors(maxcolors=1 << 20)) > 10


def test_the_exported_pytrees_module_builds_the_same_tree(tmp_path: Path) -> None:
    import py_trees

    source = ok("export", FIG1_TEXT, "--format", "pytrees")
    namespace: dict = {}
    exec(compile(source, "tree.py", "exec"), namespace)
    assert namespace["TOKENS"] == FIG1
    root = namespace["create_root"](lambda token: py_trees.behaviours.Success(name=token))
    assert isinstance(root, py_trees.composites.Selector) and root.memory is False
    assert [child.name for child in root.children] == ["task_done?", "Sequence"]
    assert [child.name for child in root.children[1].children][:3] == ["localise", "up", "Fallback"]


def test_show_prints_the_indented_tree() -> None:
    out = ok("show", FIG1_TEXT)
    assert out.splitlines()[:3] == ["? Fallback", "├── task_done?", "└── → Sequence"]
    assert ok("show", "s( tuck pick )", "--ascii") == "-> Sequence\n|-- tuck\n`-- pick\n"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("export", FIG1_TEXT), "give --format"),
        (("export", FIG1_TEXT, "--format", "png"), "PNG is binary: give -o FILE"),
        (("export", "s( tuck", "--format", "dot"), "'s(' at 0 is never closed"),
        (("export", FIG1_TEXT, "--input", "x.txt", "--format", "dot"), "give either a TREE or --input FILE"),
        (("export", "--input", "/no/such/file", "--format", "dot"), "cannot read /no/such/file"),
        (("export", FIG1_TEXT, "--format", "btcpp", "--tree-id", "no good"), "tree ID 'no good'"),
        (("export", FIG1_TEXT, "--format", "gif"), "invalid choice"),
        (("show", "s( tuk )"), "did you mean 'tuck'?"),
        (("show",), "give either a TREE or --input FILE"),
    ],
)
def test_bad_input_is_one_error_line_and_exit_2(args: tuple[str, ...], message: str) -> None:
    done = evobt(*args)
    assert done.returncode == 2
    assert len(done.stderr.splitlines()) == 1
    assert done.stderr.startswith("error: ") and message in done.stderr
    assert "Traceback" not in done.stderr


def test_writing_to_a_missing_folder_is_one_error_line(tmp_path: Path) -> None:
    done = evobt("export", FIG1_TEXT, "-o", str(tmp_path / "no" / "tree.svg"))
    assert done.returncode == 2
    assert done.stderr.startswith("error: cannot write")


def test_a_run_folder_gives_its_reported_tree(tmp_path: Path) -> None:
    from evobt.gp.config import make_config
    from evobt.learn import learn

    run = tmp_path / "run"
    learn(make_config({"preset": "paper", "faults": "deterministic", "generations": 3, "final_episodes": 1}), run,
          quiet=True)
    tree = json.loads((run / "best.json").read_text())["text"]
    assert run_cli("export", str(run), "-o", str(tmp_path / "tree.xml"))[0] == 0
    assert run_cli("export", tree, "-o", str(tmp_path / "same.xml"))[0] == 0
    assert (tmp_path / "tree.xml").read_text() == (tmp_path / "same.xml").read_text()
    code, err = run_cli("show", str(tmp_path))
    assert code == 2 and "without a readable best.json" in err


def test_evaluate_trace_and_transfer_take_a_run_folder_for_its_tree(tmp_path: Path) -> None:
    from evobt.gp.config import make_config
    from evobt.learn import learn

    run = tmp_path / "run"
    learn(make_config({"preset": "paper", "faults": "deterministic", "generations": 3, "final_episodes": 1}), run,
          quiet=True)
    text = json.loads((run / "best.json").read_text())["text"]
    for command in (["evaluate", "--episodes", "2", "--json"], ["trace", "--episode", "0"]):
        from_folder = subprocess.run([sys.executable, "-m", "evobt", *command, str(run)], capture_output=True,
                                     text=True, check=True).stdout
        from_text = subprocess.run([sys.executable, "-m", "evobt", *command, text], capture_output=True, text=True,
                                   check=True).stdout
        assert from_folder == from_text and from_folder


def test_a_tree_too_long_for_a_file_name_is_still_a_tree() -> None:
    long_tree = "s( " + " ".join(["localise"] * 60) + " )"
    code, err = run_cli("show", long_tree)
    assert code == 0, err
