"""Pictures (PNG, SVG, DOT) and the terminal view of trees."""

from __future__ import annotations

import io
import shutil
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
from PIL import Image, ImageStat

from evobt.errors import EvobtError
from evobt.export.dot import to_dot
from evobt.export.fonts import label_width
from evobt.export.layout import layout
from evobt.export.picture import png_bytes, svg_bytes, write_png, write_svg
from evobt.export.style import STYLES
from evobt.export.terminal import render_terminal
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, is_control
from evobt.interop.agreement import REFERENCE_SOLUTIONS, random_trees

FIG1 = tuple(REFERENCE_SOLUTIONS[0][0].split())
SVG = "{http://www.w3.org/2000/svg}"


def _rgb(colour: str) -> tuple[int, int, int]:
    return int(colour[1:3], 16), int(colour[3:5], 16), int(colour[5:7], 16)


def test_the_png_decodes_is_not_blank_and_shows_both_leaf_colours(tmp_path: Path) -> None:
    path = tmp_path / "tree.png"
    write_png(FIG1, path, renderer="python")
    image = Image.open(path)
    image.load()
    assert image.format == "PNG"
    assert image.width > 400 and image.height > 150
    stat = ImageStat.Stat(image.convert("L"))
    assert stat.var[0] > 100  # white page with dark lines and coloured ovals
    colours = {colour for _count, colour in image.convert("RGB").getcolors(maxcolors=1 << 20)}
    assert _rgb(STYLES["action"].fill) in colours
    assert _rgb(STYLES["condition"].fill) in colours


def test_write_png_writes_png_whatever_the_file_suffix(tmp_path: Path) -> None:
    path = tmp_path / ".tree.png.tmp"
    write_png(FIG1, path)
    assert Image.open(path).format == "PNG"


def test_the_svg_parses_with_one_shape_and_label_per_node() -> None:
    root = ElementTree.fromstring(svg_bytes(FIG1, renderer="python"))
    assert root.tag == f"{SVG}svg"
    controls = sum(1 for token in FIG1 if is_control(token))
    leaves = sum(1 for token in FIG1 if token != UP and not is_control(token))
    assert len(root.findall(f".//{SVG}rect")) == controls + 1  # and the white page
    assert len(root.findall(f".//{SVG}ellipse")) == leaves
    texts = [text.text for text in root.findall(f".//{SVG}text")]
    assert texts.count("→") == FIG1.count(SEQUENCE)
    assert texts.count("?") == FIG1.count(FALLBACK)
    assert "have_block?" in texts and "move_pick0" in texts
    assert len(root.findall(f".//{SVG}line")) == controls + leaves - 1


def test_write_svg_writes_a_file(tmp_path: Path) -> None:
    write_svg(("tuck",), tmp_path / "t.svg")
    assert ElementTree.parse(tmp_path / "t.svg").getroot().tag == f"{SVG}svg"


def test_dot_has_boxes_for_control_nodes_and_ovals_for_leaves() -> None:
    dot = to_dot(FIG1)
    assert dot.startswith('digraph "behavior_tree" {')
    assert "ordering=out" in dot
    assert dot.count('label="→", shape=box') == FIG1.count(SEQUENCE)
    assert dot.count('label="?", shape=box') == FIG1.count(FALLBACK)
    assert dot.count("shape=ellipse") == 10
    assert 'label="have_block?", shape=ellipse, style="filled,dashed"' in dot
    assert 'label="tuck", shape=ellipse, style="filled",' in dot
    assert dot.count(" -> ") == 13


def test_no_two_nodes_of_a_row_overlap_and_children_keep_their_order() -> None:
    for tree in random_trees(200, seed=5):
        placed = layout(tree, label_width).nodes
        rows: dict[float, list] = {}
        for node in placed:
            rows.setdefault(node.y, []).append(node)
        for row in rows.values():
            row.sort(key=lambda node: node.x)
            for left, right in zip(row, row[1:], strict=False):
                assert left.x + left.width / 2 <= right.x - right.width / 2 + 1e-6
        for index in range(len(placed)):
            kids = [child for child in placed if child.parent == index]
            assert [child.x for child in kids] == sorted(child.x for child in kids)


def test_a_very_deep_tree_can_be_drawn_as_svg() -> None:
    depth = 3000
    deep = tuple(SEQUENCE if k % 2 == 0 else FALLBACK for k in range(depth)) + ("tuck",) + (UP,) * depth
    assert svg_bytes(deep, renderer="python").count(b"<ellipse") == 1


def test_a_tree_too_large_for_a_png_is_an_error_not_a_crash() -> None:
    wide = (SEQUENCE, *["move_place"] * 20_000, UP)
    with pytest.raises(EvobtError, match="too large to draw as PNG"):
        png_bytes(wide, renderer="python")


def test_tokens_that_are_not_a_tree_cannot_be_drawn() -> None:
    with pytest.raises(EvobtError, match="not a well-formed tree"):
        png_bytes((SEQUENCE, "tuck"))


@pytest.mark.skipif(shutil.which("dot") is not None, reason="Graphviz is installed")
def test_asking_for_graphviz_without_it_is_an_error() -> None:
    with pytest.raises(EvobtError, match="Graphviz"):
        png_bytes(FIG1, renderer="graphviz")


@pytest.mark.skipif(shutil.which("dot") is None, reason="Graphviz is not installed")
def test_graphviz_draws_the_png_when_installed() -> None:
    image = Image.open(io.BytesIO(png_bytes(FIG1, renderer="graphviz")))
    assert ImageStat.Stat(image.convert("L")).var[0] > 100


def test_the_terminal_view_of_fig1() -> None:
    assert render_terminal(FIG1) == (
        "? Fallback\n"
        "├── task_done?\n"
        "└── → Sequence\n"
        "    ├── localise\n"
        "    ├── up\n"
        "    ├── ? Fallback\n"
        "    │   ├── have_block?\n"
        "    │   └── → Sequence\n"
        "    │       ├── tuck\n"
        "    │       └── move_pick0\n"
        "    ├── down\n"
        "    ├── pick\n"
        "    ├── move_place\n"
        "    └── place\n"
    )


def test_the_ascii_terminal_view() -> None:
    assert render_terminal(("s(", "f(", "have_block?", "pick", ")", "place", ")"), ascii_only=True) == (
        "-> Sequence\n|-- ? Fallback\n|   |-- have_block?\n|   `-- pick\n`-- place\n"
    )


def test_the_terminal_view_of_a_lone_leaf_and_of_a_deep_tree() -> None:
    assert render_terminal(("tuck",)) == "tuck\n"
    deep = (SEQUENCE, FALLBACK) * 500 + ("tuck",) + (UP,) * 1000
    lines = render_terminal(deep).splitlines()
    assert len(lines) == 1001
    assert lines[-1].endswith("└── tuck")
