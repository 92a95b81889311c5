"""The ``evobt evaluate`` contract, run as a user runs it, and the Python API beside it."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import evobt
from evobt.errors import EvobtError, TreeError

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
SCENARIO2 = (
    "f( task_done? s( up f( have_block? s( localise table1_visited? move_pick0 ) s( tuck table2_visited? "
    "f( move_pick1 ) ) move_pick2 ) down pick move_place place ) )"
)
LAST_CHILD_CONDITION = "f( task_done? up s( localise up tuck have_block? ) )"
JSON_KEYS = {"fitness_mean", "fitness_std", "completed_fraction", "episodes", "length"}


def evobt_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "evobt", *args], capture_output=True, text=True, cwd=cwd, timeout=120, check=False
    )


def json_lines(result: subprocess.CompletedProcess[str]) -> list[dict]:
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""
    return [json.loads(line) for line in result.stdout.splitlines()]


def assert_user_error(result: subprocess.CompletedProcess[str], *fragments: str) -> str:
    """Exit code 2, nothing on stdout, one 'error:' line on stderr and no traceback."""
    assert result.returncode == 2, (result.stdout, result.stderr)
    assert result.stdout == ""
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ")
    assert "Traceback" not in result.stderr
    for fragment in fragments:
        assert fragment in lines[0]
    return lines[0]


# ----- results -----


def test_text_tree_prints_a_table() -> None:
    result = evobt_cli("evaluate", FIG1)
    assert result.returncode == 0 and result.stderr == ""
    header, row = result.stdout.splitlines()
    assert header.split() == ["fitness_mean", "fitness_std", "completed", "episodes", "length", "tree"]
    fields = row.split()
    assert float(fields[0]) == pytest.approx(-15.014, abs=0.05)
    assert float(fields[2]) == 1.0 and fields[3:5] == ["20", "14"]
    assert " ".join(fields[5:]) == FIG1


def test_json_output_has_the_contract_keys_and_the_defaults() -> None:
    (summary,) = json_lines(evobt_cli("evaluate", FIG1, "--json"))
    assert set(summary) >= JSON_KEYS
    expected = evobt.evaluate(FIG1, scenario=1, faults="deterministic", delta=0.0, episodes=20, seed=0)
    assert summary["fitness_mean"] == expected.fitness_mean
    assert summary["fitness_std"] == expected.fitness_std
    assert summary["completed_fraction"] == 1.0
    assert summary["episodes"] == 20
    assert summary["length"] == 14


def test_json_tree_form_gives_the_same_result() -> None:
    as_text = json_lines(evobt_cli("evaluate", FIG1, "--json"))
    as_json = json_lines(evobt_cli("evaluate", json.dumps(FIG1.split()), "--json"))
    assert as_json == as_text


def test_options_reach_the_evaluation() -> None:
    args = ("--scenario", "2", "--faults", "stoch3", "--delta", "150", "--episodes", "7", "--seed", "3")
    (summary,) = json_lines(evobt_cli("evaluate", SCENARIO2, *args, "--json"))
    expected = evobt.evaluate(SCENARIO2, scenario=2, faults="stoch3", delta=150.0, episodes=7, seed=3)
    assert summary["episodes"] == 7
    assert summary["fitness_mean"] == expected.fitness_mean
    assert summary["completed_fraction"] == expected.completed_fraction


def test_seed_changes_the_noise() -> None:
    (first,) = json_lines(evobt_cli("evaluate", FIG1, "--json"))
    (second,) = json_lines(evobt_cli("evaluate", FIG1, "--json", "--seed", "1"))
    assert first["fitness_mean"] != second["fitness_mean"]


def test_input_file_gives_one_result_per_line_in_order(tmp_path: Path) -> None:
    trees = ["f( localise )", json.dumps(FIG1.split()), "s( up tuck f( have_block? localise ) move_pick0 )", "tuck"]
    path = tmp_path / "trees.txt"
    path.write_text("\n".join(trees) + "\n", encoding="utf-8")
    summaries = json_lines(evobt_cli("evaluate", "--input", str(path), "--json"))
    assert [s["length"] for s in summaries] == [2, 14, 7, 1]
    assert [s["fitness_mean"] for s in summaries] == [evobt.evaluate(tree).fitness_mean for tree in trees]
    table = evobt_cli("evaluate", "--input", str(path))
    assert table.returncode == 0
    assert len(table.stdout.splitlines()) == 1 + len(trees)


def test_input_file_with_a_byte_order_mark(tmp_path: Path) -> None:
    path = tmp_path / "bom.txt"
    path.write_bytes(b"\xef\xbb\xbf" + FIG1.encode() + b"\r\n")
    (summary,) = json_lines(evobt_cli("evaluate", "--input", str(path), "--json"))
    assert summary["completed_fraction"] == 1.0


def test_any_vocabulary_token_is_accepted_without_check() -> None:
    (summary,) = json_lines(evobt_cli("evaluate", "f( move_rand_5 all_up not_have_block? stretch )", "--json"))
    assert summary["length"] == 5
    (violating,) = json_lines(evobt_cli("evaluate", LAST_CHILD_CONDITION, "--json"))
    assert violating["episodes"] == 20


def test_deeply_nested_tree_is_evaluated() -> None:
    depth = 1500
    tree = " ".join(["s(", "f("] * depth) + " localise " + " ".join([")"] * (2 * depth))
    (summary,) = json_lines(evobt_cli("evaluate", tree, "--json", "--episodes", "2", "--engine", "reference"))
    assert summary["length"] == 2 * depth + 1


# ----- --check -----


def test_check_reports_a_structural_violation() -> None:
    line = assert_user_error(evobt_cli("evaluate", LAST_CHILD_CONDITION, "--check"))
    assert line == "error: token 7 'have_block?' is the last child of 's(' at 3"


def test_check_passes_a_valid_tree() -> None:
    (summary,) = json_lines(evobt_cli("evaluate", FIG1, "--check", "--json"))
    assert summary["completed_fraction"] == 1.0


def test_check_with_a_pool() -> None:
    assert json_lines(evobt_cli("evaluate", FIG1, "--check", "--pool", "scenario1", "--json"))
    assert_user_error(
        evobt_cli("evaluate", "f( localise move_pick1 )", "--check", "--pool", "scenario1"),
        "token 2 'move_pick1' is not in the pool",
    )


def test_check_names_the_line_of_the_input_file(tmp_path: Path) -> None:
    path = tmp_path / "trees.txt"
    path.write_text(f"{FIG1}\nf( pick f( place ) )\n", encoding="utf-8")
    assert_user_error(evobt_cli("evaluate", "--input", str(path), "--check"), f"{path}:2: token 2 'f('")


# ----- bad input -----


@pytest.mark.parametrize(
    ("tree", "fragment"),
    [
        ("f( pick s( place )", "'f(' at 0 is never closed"),
        ("f( pick ) place", "token 2 ')' closes the root"),
        ("f( s( ) pick )", "token 2 ')' closes 's(' at 1"),
        ("pick place", "token 0 'pick' is a leaf"),
        ("f( task_done? localize )", "token 2 'localize' is not in the vocabulary; did you mean 'localise'?"),
        ("", "the tree is empty"),
        ('["f(", "pick"', "not valid JSON"),
        ('["f(", 7, ")"]', "token 1 7 is not a string"),
        ("[" + "9" * 5000 + "]", "not valid JSON"),
        ("[" * 50_000, "not valid JSON"),
    ],
    ids=[
        "unbalanced",
        "root-closed-early",
        "childless",
        "leaf-then-tokens",
        "unknown-token",
        "empty",
        "bad-json",
        "json-non-string",
        "json-huge-int",
        "json-too-deep",
    ],
)
def test_malformed_trees(tree: str, fragment: str) -> None:
    assert_user_error(evobt_cli("evaluate", tree), fragment)


@pytest.mark.parametrize(
    "options",
    [
        ("--scenario", "4"),
        ("--scenario", "one"),
        ("--faults", "stoch9"),
        ("--delta", "-1"),
        ("--delta", "nan"),
        ("--delta", "inf"),
        ("--delta", "lots"),
        ("--episodes", "0"),
        ("--episodes", "2.5"),
        ("--seed", "-1"),
        ("--seed", str(2**63)),
        ("--engine", "warp"),
        ("--pool", "scenario1"),
        ("--check", "--pool", "nope"),
        ("--frobnicate",),
        ("--episodes",),
    ],
)
def test_bad_options(options: tuple[str, ...]) -> None:
    assert_user_error(evobt_cli("evaluate", FIG1, *options))


def test_tree_argument_that_is_not_utf8() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "evobt", "evaluate", b"f( \xff\xfe )"], capture_output=True, text=True, check=False
    )
    assert_user_error(result, "token 1", "is not in the vocabulary")


def test_tree_and_input_are_exclusive(tmp_path: Path) -> None:
    path = tmp_path / "trees.txt"
    path.write_text(FIG1 + "\n", encoding="utf-8")
    assert_user_error(evobt_cli("evaluate", FIG1, "--input", str(path)), "either a TREE or --input")
    assert_user_error(evobt_cli("evaluate"), "either a TREE or --input")


def test_missing_command() -> None:
    assert_user_error(evobt_cli())


def test_missing_file(tmp_path: Path) -> None:
    assert_user_error(evobt_cli("evaluate", "--input", str(tmp_path / "absent.txt")), "cannot read")


def test_directory_instead_of_a_file(tmp_path: Path) -> None:
    assert_user_error(evobt_cli("evaluate", "--input", str(tmp_path)), "cannot read")


def test_binary_file(tmp_path: Path) -> None:
    path = tmp_path / "trees.bin"
    path.write_bytes(bytes(range(256)) * 4)
    assert_user_error(evobt_cli("evaluate", "--input", str(path)), "not UTF-8 text")


def test_file_of_text_that_is_no_tree(tmp_path: Path) -> None:
    path = tmp_path / "notes.txt"
    path.write_text("f( localise )\nhello\x00world\n", encoding="utf-8")
    assert_user_error(evobt_cli("evaluate", "--input", str(path)), f"{path}:2: token 0")


def test_empty_file(tmp_path: Path) -> None:
    path = tmp_path / "empty.txt"
    path.write_text("\n\n", encoding="utf-8")
    assert_user_error(evobt_cli("evaluate", "--input", str(path)), "no trees")


# ----- the Python API -----


def test_api_accepts_both_forms_and_token_lists() -> None:
    from_text = evobt.evaluate(FIG1)
    assert evobt.evaluate(json.dumps(FIG1.split())).fitness == from_text.fitness
    assert evobt.evaluate(FIG1.split()).fitness == from_text.fitness
    assert from_text.tree == tuple(FIG1.split())
    assert from_text.episodes == 20 and len(from_text.completed) == 20
    assert from_text.length == 14
    assert from_text.fitness_mean == pytest.approx(-15.014, abs=0.05)
    assert from_text.summary()["tree"] == FIG1


def test_api_summary_matches_the_json_keys() -> None:
    assert set(evobt.evaluate("f( localise )").summary()) >= JSON_KEYS


def test_episode_k_depends_only_on_the_seed_and_k() -> None:
    tree = "f( cube0_placed? s( up have_block? move_place down place ) s( tuck localise move_pick0 down pick tuck ) )"
    ten = evobt.evaluate(tree, faults="stoch4", episodes=10, seed=5)
    five = evobt.evaluate(tree, faults="stoch4", episodes=5, seed=5)
    assert ten.fitness[:5] == five.fitness
    many = evobt.evaluate_many([FIG1, tree], faults="stoch4", episodes=10, seed=5)
    assert many[1].fitness == ten.fitness
    assert evobt.evaluate_many([tree, FIG1], faults="stoch4", episodes=10, seed=5)[0].fitness == ten.fitness


def test_api_refuses_malformed_trees() -> None:
    with pytest.raises(TreeError, match="never closed"):
        evobt.evaluate("f( pick")
    with pytest.raises(TreeError, match="not a string"):
        evobt.evaluate(["f(", 3, ")"])


@pytest.mark.parametrize(
    "options",
    [
        {"scenario": 4},
        {"scenario": True},
        {"faults": "stoch9"},
        {"delta": -1.0},
        {"delta": float("nan")},
        {"episodes": 0},
        {"episodes": 2.0},
        {"seed": -1},
        {"engine": "warp"},
    ],
)
def test_api_refuses_bad_options(options: dict) -> None:
    with pytest.raises(EvobtError):
        evobt.evaluate(FIG1, **options)
