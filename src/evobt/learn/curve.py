"""curve.png with Pillow: best fitness against episodes, with title, axis labels, ticks and grid.

matplotlib drew it before, but importing matplotlib costs about half a second in every
run process (several times a short run's own work); Pillow draws this one plot in a few
milliseconds. Experiment reports (one per experiment) still use matplotlib.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from PIL import Image, ImageDraw

from evobt.export.fonts import font
from evobt.export.png_encoding import encode_png

WIDTH, HEIGHT = 600, 400  # pixels, as matplotlib's 6 x 4 inches at 100 dpi were
LEFT, RIGHT, TOP, BOTTOM = 78, 24, 36, 52  # margins around the plot
TICK_LENGTH = 4
TEXT_SIZE, TITLE_SIZE = 13, 16  # matplotlib's 10 and 12 points at 100 dpi
X_TICKS, Y_TICKS = 8, 7  # at most about this many ticks
LINE_COLOUR, GRID_COLOUR, INK = "#1f77b4", "#e6e6e6", "#000000"
Y_FLOOR, Y_PAD = -1000.0, 10.0  # the y axis starts at most this low, with this room above and below
OFF_PLOT = 10  # curve points beyond the plot are drawn at most this many plot heights away


def nice_ticks(low: float, high: float, count: int, whole: bool = False) -> tuple[list[float], float]:
    """Round ticks inside [low, high], at most about ``count``, and their step (1, 2, 2.5 or 5
    times a power of ten; at least 1 if ``whole``, for counts such as episodes)."""
    raw = max((high - low) / count, 1.0) if whole else (high - low) / count
    magnitude = 10.0 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1.0, 2.0, 2.5, 5.0, 10.0) if m * magnitude >= raw * (1 - 1e-9))
    first, last = math.ceil(low / step - 1e-9), math.floor(high / step + 1e-9)
    return [k * step for k in range(first, last + 1)], step


def tick_label(value: float, step: float) -> str:
    """``value`` with as many decimals as the step needs (none for whole steps); steps of ten
    thousand and more are written 50k, 100k, ... so that long labels do not run into each other."""
    if step >= 10_000:
        return tick_label(value / 1000, step / 1000) + ("k" if value else "")
    decimals = 0
    while decimals < 6 and abs(step * 10**decimals - round(step * 10**decimals)) > 1e-6 * step * 10**decimals:
        decimals += 1
    text = f"{value:.{decimals}f}"
    return "0" if float(text) == 0 else text


def _limits(values: Sequence[float], margin: float) -> tuple[float, float]:
    low, high = min(values), max(values)
    pad = (high - low) * margin if high > low else 1.0
    return low - pad, high + pad


def _y_label(text: str, size: int) -> Image.Image:
    """``text`` turned a quarter to the left, as a mask."""
    box = ImageDraw.Draw(Image.new("L", (1, 1))).textbbox((0, 0), text, font=font(size), anchor="lt")
    label = Image.new("L", (box[2], box[3]), 0)
    ImageDraw.Draw(label).text((0, 0), text, fill=255, font=font(size), anchor="lt")
    return label.rotate(90, expand=True)


def render_curve(episodes: Sequence[int], fitness: Sequence[float], title: str) -> bytes:
    """PNG bytes of the curve; points that are not finite are left out."""
    points = [(float(x), float(y)) for x, y in zip(episodes, fitness, strict=True) if math.isfinite(y)]
    x_low, x_high = _limits([x for x, _ in points] or [0.0], 0.05)
    ys = [y for _, y in points] or [0.0]
    floor = Y_FLOOR if max(ys) > Y_FLOOR else min(ys)  # a curve wholly below the floor is drawn whole
    y_low, y_high = max(min(ys), floor) - Y_PAD, max(ys) + Y_PAD
    width, height = WIDTH - LEFT - RIGHT, HEIGHT - TOP - BOTTOM

    def column(x: float) -> float:
        return (x - x_low) / (x_high - x_low) * width

    def row(y: float) -> float:
        return min(max((y_high - y) / (y_high - y_low) * height, -OFF_PLOT * height), (OFF_PLOT + 1) * height)

    x_ticks, x_step = nice_ticks(x_low, x_high, X_TICKS, whole=True)
    y_ticks, y_step = nice_ticks(y_low, y_high, Y_TICKS)
    plot = Image.new("RGB", (width, height), "#ffffff")  # its own image, so that the curve is clipped to it
    draw = ImageDraw.Draw(plot)
    for x in x_ticks:
        draw.line([(column(x), 0), (column(x), height)], fill=GRID_COLOUR)
    for y in y_ticks:
        draw.line([(0, row(y)), (width, row(y))], fill=GRID_COLOUR)
    line = [(column(x), row(y)) for x, y in points]
    if len(line) == 1:
        (x, y), radius = line[0], 3
        draw.ellipse((x - radius, y - radius, x + radius, y + radius), fill=LINE_COLOUR)
    elif line:
        draw.line(line, fill=LINE_COLOUR, width=2, joint="curve")

    image = Image.new("RGB", (WIDTH, HEIGHT), "#ffffff")
    image.paste(plot, (LEFT, TOP))
    draw = ImageDraw.Draw(image)
    right, bottom = LEFT + width, TOP + height
    draw.rectangle((LEFT, TOP, right, bottom), outline=INK)
    text = font(TEXT_SIZE)
    for x in x_ticks:
        at = LEFT + column(x)
        draw.line([(at, bottom), (at, bottom + TICK_LENGTH)], fill=INK)
        draw.text((at, bottom + TICK_LENGTH + 3), tick_label(x, x_step), fill=INK, font=text, anchor="ma")
    for y in y_ticks:
        at = TOP + row(y)
        draw.line([(LEFT - TICK_LENGTH, at), (LEFT, at)], fill=INK)
        draw.text((LEFT - TICK_LENGTH - 3, at), tick_label(y, y_step), fill=INK, font=text, anchor="rm")
    draw.text(((LEFT + right) / 2, HEIGHT - 6), "episodes", fill=INK, font=text, anchor="md")
    draw.text(((LEFT + right) / 2, TOP - 8), title, fill=INK, font=font(TITLE_SIZE), anchor="md")
    label = _y_label("best fitness", TEXT_SIZE)
    image.paste(INK, (8, (TOP + bottom - label.height) // 2), label)
    return encode_png(image)
