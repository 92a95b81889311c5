"""A picture of one traced episode: the leaves against the ticks, coloured by status.

One row per leaf of the tree (in token order, under a row for the root), one column per
tick; a cell is green where the leaf returned SUCCESS, red for FAILURE, amber for
RUNNING, and blank where it did not run. A scenario that plays several cube layouts
gets one panel per layout. The picture is laid out once as rectangles and texts, then
written as SVG by hand or as PNG with Pillow, in DejaVu Sans (see :mod:`evobt.export.fonts`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from xml.sax.saxutils import escape

from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.evaluate.trace_record import EpisodeTrace, Play
from evobt.export.fonts import font
from evobt.export.png_encoding import encode_png
from evobt.export.style import FONT_FAMILY
from evobt.genome.tokens import is_control

STATUS_COLOURS = {Status.SUCCESS: "#4caf50", Status.FAILURE: "#e53935", Status.RUNNING: "#ffb300"}
STATUS_WORDS = {Status.SUCCESS: "success", Status.FAILURE: "failure", Status.RUNNING: "running"}
GRID_COLOUR = "#e0e0e0"
TEXT_COLOUR = "#000000"
NOTE_COLOUR = "#555555"
TEXT_SIZE = 12
TITLE_SIZE = 14
ROW_HEIGHT = 18
MARGIN = 12
GAP = 6
PANEL_GAP = 26
MAX_CELL, MIN_CELL = 16, 3
TARGET_GRID_WIDTH = 960
MAX_PIXELS = 40_000_000
PNG_SCALE = 2.0
LEGEND_NOTE = "blank: not ticked; columns: ticks"


@dataclass(frozen=True)
class Box:
    x: float
    y: float
    width: float
    height: float
    fill: str
    stroke: str | None = None


@dataclass(frozen=True)
class Label:
    x: float
    y: float
    text: str
    size: int = TEXT_SIZE
    colour: str = TEXT_COLOUR
    bold: bool = False
    anchor: str = "start"
    """``start`` (left), ``middle`` or ``end`` (right); ``y`` is the text's middle."""


@dataclass(frozen=True)
class Drawing:
    width: float
    height: float
    boxes: tuple[Box, ...]
    labels: tuple[Label, ...]


def _width(text: str, size: int = TEXT_SIZE, bold: bool = False) -> float:
    return font(size, bold).getlength(text)


def leaf_labels(trace: EpisodeTrace) -> list[str]:
    """Each leaf's token, indented by its depth; a token used twice is numbered (``localise #2``)."""
    labels, seen, depth = [], {}, 0
    for token in trace.tree:
        if is_control(token):
            depth += 1
        elif token == ")":
            depth -= 1
        else:
            seen[token] = seen.get(token, 0) + 1
            number = f" #{seen[token]}" if trace.tree.count(token) > 1 else ""
            labels.append("  " * (depth - 1) + token + number)
    return labels


def ending_line(play: Play) -> str:
    goal = "goal reached" if play.goal else "goal not reached"
    return f"ended at tick {play.ending.tick}: {play.ending.describe()}; {goal}"


def outcome_line(trace: EpisodeTrace) -> str:
    completed = "completed" if trace.completed else "not completed"
    if trace.fitness is None:
        return f"episode {trace.episode} of seed {trace.seed}: {completed}"
    return f"episode {trace.episode} of seed {trace.seed}: fitness {trace.fitness:.2f}, {completed}"


def layout_trace(trace: EpisodeTrace) -> Drawing:
    """Rectangles and texts of the picture, in pixels."""
    rows = ["root", *leaf_labels(trace)]
    longest = max(len(play.ticks) for play in trace.plays)
    cell = max(MIN_CELL, min(MAX_CELL, TARGET_GRID_WIDTH // max(longest, 1)))
    label_width = max(_width(row) for row in rows) + GAP
    boxes: list[Box] = []
    labels: list[Label] = []
    y = MARGIN + TITLE_SIZE / 2
    labels.append(Label(MARGIN, y, trace.setting, TITLE_SIZE, bold=True))
    y += TITLE_SIZE + 4
    labels.append(Label(MARGIN, y, outcome_line(trace)))
    y += ROW_HEIGHT
    grid_x = MARGIN + label_width
    width = grid_x + longest * cell
    for play in trace.plays:
        if play.title:
            y += GAP
            labels.append(Label(MARGIN, y, play.title, bold=True))
            y += ROW_HEIGHT
        top = y - ROW_HEIGHT / 2 + GAP
        for index, row in enumerate(rows):
            middle = top + index * ROW_HEIGHT + ROW_HEIGHT / 2
            labels.append(Label(MARGIN, middle, row, bold=index == 0))
        for column, tick in enumerate(play.ticks):
            x = grid_x + column * cell
            boxes.append(Box(x, top, cell, ROW_HEIGHT * len(rows), "#ffffff", GRID_COLOUR))
            cells = [(0, tick.root), *((position + 1, status) for position, status in tick.leaves)]
            for row, status in cells:
                boxes.append(Box(x, top + row * ROW_HEIGHT + 1, cell, ROW_HEIGHT - 2, STATUS_COLOURS[status]))
        bottom = top + ROW_HEIGHT * len(rows)
        step = 5 if cell >= 8 else 10 * math.ceil(40 / (cell * 10))
        for number in range(step, len(play.ticks) + 1, step):
            x = grid_x + (number - 0.5) * cell
            labels.append(Label(x, bottom + 9, str(number), 10, NOTE_COLOUR, anchor="middle"))
        y = bottom + 22
        labels.append(Label(MARGIN, y, ending_line(play)))
        width = max(width, MARGIN + _width(ending_line(play)))
        y += PANEL_GAP
    x = MARGIN
    y += GAP
    for status in (Status.SUCCESS, Status.FAILURE, Status.RUNNING):
        boxes.append(Box(x, y - 6, 12, 12, STATUS_COLOURS[status]))
        labels.append(Label(x + 16, y, STATUS_WORDS[status]))
        x += 16 + _width(STATUS_WORDS[status]) + 14
    labels.append(Label(x, y, LEGEND_NOTE, colour=NOTE_COLOUR))
    width = max(width, x + _width(LEGEND_NOTE), MARGIN + _width(trace.setting, TITLE_SIZE, True))
    return Drawing(width + MARGIN, y + ROW_HEIGHT, tuple(boxes), tuple(labels))


def trace_svg(trace: EpisodeTrace) -> str:
    """The picture as a standalone SVG document."""
    drawing = layout_trace(trace)
    out = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{drawing.width:.0f}" height="{drawing.height:.0f}" '
        f'viewBox="0 0 {drawing.width:.1f} {drawing.height:.1f}">',
        f'<rect x="0" y="0" width="{drawing.width:.1f}" height="{drawing.height:.1f}" fill="#ffffff"/>',
    ]
    for box in drawing.boxes:
        stroke = f' stroke="{box.stroke}" stroke-width="0.5"' if box.stroke else ""
        out.append(
            f'<rect x="{box.x:.1f}" y="{box.y:.1f}" width="{box.width:.1f}" height="{box.height:.1f}" '
            f'fill="{box.fill}"{stroke}/>'
        )
    out.append(f'<g font-family="{FONT_FAMILY}" dominant-baseline="central">')
    for label in drawing.labels:
        weight = ' font-weight="bold"' if label.bold else ""
        out.append(
            f'<text x="{label.x:.1f}" y="{label.y:.1f}" font-size="{label.size}" fill="{label.colour}" '
            f'text-anchor="{label.anchor}" xml:space="preserve"{weight}>{escape(label.text)}</text>'
        )
    out.append("</g>")
    out.append("</svg>")
    return "\n".join(out) + "\n"


_PIL_ANCHORS = {"start": "lm", "middle": "mm", "end": "rm"}


def trace_png(trace: EpisodeTrace, scale: float = PNG_SCALE) -> bytes:
    """The picture as PNG bytes; ``scale`` multiplies every length (2 gives crisp text)."""
    from PIL import Image, ImageDraw

    drawing = layout_trace(trace)
    size = (math.ceil(drawing.width * scale), math.ceil(drawing.height * scale))
    if size[0] * size[1] > MAX_PIXELS:
        raise EvobtError(f"the trace is too large to draw as PNG ({size[0]}x{size[1]} pixels); write SVG instead")
    image = Image.new("RGB", size, "#ffffff")
    draw = ImageDraw.Draw(image)
    for box in drawing.boxes:
        corners = (box.x * scale, box.y * scale, (box.x + box.width) * scale, (box.y + box.height) * scale)
        draw.rectangle(corners, fill=box.fill, outline=box.stroke)
    for label in drawing.labels:
        draw.text((label.x * scale, label.y * scale), label.text, fill=label.colour,
                  font=font(label.size * scale, label.bold), anchor=_PIL_ANCHORS[label.anchor])
    return encode_png(image)
