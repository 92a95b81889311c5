"""Fixed costs: what ``evobt --version``, ``--help``, ``import evobt`` and a command import,
what ``evobt learn`` imports, and its curve.png drawn without matplotlib."""

from __future__ import annotations

import contextlib
import io
import subprocess
import sys
from pathlib import Path

import pytest
from PIL import Image

from evobt.cli import COMMANDS, build_parser, main, module_name
from evobt.export.png_encoding import encode_png
from evobt.learn.curve import HEIGHT, LINE_COLOUR, WIDTH, nice_ticks, render_curve, tick_label

# Each is imported by some command, never by a learning run.
NOT_FOR_LEARNING = (
    "numpy", "matplotlib", "ray", "mujoco", "py_trees", "behaviortreepy", "multiprocessing", "defusedxml",
    "xml.sax.saxutils", "evobt.experiments", "evobt.bench", "evobt.interop", "evobt.sims", "evobt.cli.experiment",
    "evobt.tasks.check", "evobt.evaluate.api", "importlib.resources", "tempfile", "zipfile", "difflib",
    "PIL.PngImagePlugin", "PIL.JpegImagePlugin",
)


def test_a_learning_run_imports_only_what_it_uses(tmp_path: Path) -> None:
    probe = (
        "import sys\n"
        "from evobt.cli import main\n"
        f"code = main(['learn', '--generations', '2', '--out', {str(tmp_path / 'run')!r}, '--quiet'])\n"
        f"print(code, [name for name in {NOT_FOR_LEARNING!r} if name in sys.modules])\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == "0 []", done.stderr
    assert (tmp_path / "run" / "curve.png").stat().st_size > 0


def _evobt_modules_after(code: str) -> list[str]:
    probe = f"import sys\n{code}\nprint(sorted(m for m in sys.modules if m.startswith('evobt')))"
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    return eval(done.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("flag", ["--version", "--help"])
def test_version_and_help_import_no_command(flag: str) -> None:
    code = f"from evobt.cli import main\ntry:\n    main([{flag!r}])\nexcept SystemExit:\n    pass"
    assert _evobt_modules_after(code) == ["evobt", "evobt.cli", "evobt.errors", "evobt.evaluate", "evobt.gp",
                                          "evobt.gp.compiled", "evobt.plan", "evobt.plan.scoring", "evobt.version"]


def test_import_evobt_is_light_and_its_api_loads_on_use() -> None:
    assert _evobt_modules_after("import evobt") == ["evobt", "evobt.evaluate", "evobt.gp", "evobt.gp.compiled",
                                                    "evobt.plan", "evobt.plan.scoring", "evobt.version"]
    probe = (
        "import evobt\n"
        "import evobt.learn.session\n"  # imports the evobt.evaluate sub-package's modules
        "from evobt.evaluate import api\n"
        "from evobt.tasks import check\n"
        "from evobt.gp.compiled import compiled_module\n"
        "print(evobt.evaluate is api.evaluate, evobt.Evaluation is api.Evaluation,\n"
        "      evobt.check_task is check.check_task, compiled_module().__name__)\n"
    )
    done = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=60, check=True)
    assert done.stdout.split() == ["True", "True", "True", "evobt.fast.variation"]
    with pytest.raises(AttributeError, match="has no attribute 'evaluat'"):
        import evobt

        evobt.evaluat  # noqa: B018


def test_a_command_imports_its_own_module_only() -> None:
    code = "from evobt.cli import main\nmain(['show', 's( localise pick )', '--ascii'])"
    modules = set(_evobt_modules_after(code))
    assert {module_name(command) for command in COMMANDS} & modules == {"evobt.cli.show"}
    assert not {"evobt.gp.config", "evobt.fast.variation", "evobt.evaluate.api", "evobt.learn"} & modules


def _words(text: str) -> str:
    return " ".join(text.split())


def test_help_lists_every_command_with_the_line_its_module_registers() -> None:
    listing = _words(build_parser().format_help())
    for command, line in COMMANDS.items():
        assert f" {command} {line} " in listing, command
        assert f" {command} {line} " in _words(build_parser(command).format_help()), command


@pytest.mark.parametrize("command", list(COMMANDS))
def test_each_command_answers_help(command: str) -> None:
    printed = io.StringIO()
    with contextlib.redirect_stdout(printed), pytest.raises(SystemExit) as done:
        main([command, "--help"])
    assert done.value.code == 0
    assert printed.getvalue().startswith(f"usage: evobt {command} ")


def test_the_curve_is_a_png_with_its_line_inside_the_axes() -> None:
    episodes = list(range(30, 30 * 500, 30))
    fitness = [-790.0 + 775.0 * index / len(episodes) for index in range(len(episodes))]
    image = Image.open(io.BytesIO(render_curve(episodes, fitness, "scenario 1, stoch3, seed 0"))).convert("RGB")
    assert image.size == (WIDTH, HEIGHT)
    blue = tuple(int(LINE_COLOUR[k : k + 2], 16) for k in (1, 3, 5))
    columns = [x for x in range(WIDTH) for y in range(0, HEIGHT, 2) if image.getpixel((x, y)) == blue]
    assert columns and min(columns) > 60 and max(columns) < WIDTH - 10
    dark = sum(1 for x in range(0, 70) for y in range(HEIGHT) if sum(image.getpixel((x, y))) < 200)
    assert dark > 100  # the y tick labels and the axis label


@pytest.mark.parametrize(
    ("episodes", "fitness"),
    [
        ([30], [-788.0]),
        ([30, 60], [float("nan"), float("inf")]),
        ([30, 60, 90], [-5e9, -700.0, -15.0]),
        ([30, 60, 90], [-1700.0, -1650.0, -1630.0]),  # wholly below the -1000 floor (three cubes)
        ([], []),
    ],
)
def test_odd_curves_still_draw(episodes: list[int], fitness: list[float]) -> None:
    assert Image.open(io.BytesIO(render_curve(episodes, fitness, "t"))).size == (WIDTH, HEIGHT)


def test_ticks_are_round_and_labels_are_short() -> None:
    assert nice_ticks(-700.0, 14_500.0, 8, whole=True) == ([0.0, 2000.0, 4000.0, 6000.0, 8000.0, 10000.0, 12000.0,
                                                           14000.0], 2000.0)
    assert nice_ticks(28.9, 31.1, 8, whole=True) == ([29.0, 30.0, 31.0], 1.0)
    assert nice_ticks(-798.0, -776.0, 7)[1] == 5.0
    assert [tick_label(value, 50_000.0) for value in (0.0, 50_000.0, 250_000.0)] == ["0", "50k", "250k"]
    assert [tick_label(value, 2.5) for value in (-7.5, -5.0, -0.0)] == ["-7.5", "-5.0", "0"]
    assert tick_label(0.30000000000000004, 0.1) == "0.3"


def test_pictures_are_written_as_png_with_every_pixel_kept() -> None:
    image = Image.new("RGB", (37, 11), "#ffffff")
    for x in range(37):
        image.putpixel((x, x % 11), (x * 7 % 256, 255 - x, 3 * x))
    data = encode_png(image)
    back = Image.open(io.BytesIO(data))
    assert back.format == "PNG" and back.mode == "RGB" and back.size == (37, 11)
    assert back.tobytes() == image.tobytes()
    with pytest.raises(ValueError, match="RGB pictures, not L"):
        encode_png(Image.new("L", (2, 2)))
