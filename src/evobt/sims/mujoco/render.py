"""A filmstrip of an episode's key frames, from MuJoCo's offscreen renderer.

Headless machines need an EGL (or OSMesa) OpenGL library; :func:`load_mujoco` picks EGL
unless ``MUJOCO_GL`` is set.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from evobt.errors import EvobtError
from evobt.sims.mujoco.world import MujocoWorld

FRAME_W, FRAME_H = 320, 240
MAX_FRAMES = 12
COLUMNS = 4


class Filmstrip:
    """Collects a captioned frame at each event an episode reports."""

    def __init__(self) -> None:
        self.frames: list[tuple[np.ndarray, str]] = []
        self._renderer = None
        self._model = None

    def __call__(self, w: MujocoWorld, label: str) -> None:
        if self._model is not w.model:
            self.close()
            try:
                self._renderer = w.mj.Renderer(w.model, FRAME_H, FRAME_W)
            except Exception as exc:  # the GL backend is a system matter, reported in one line
                raise EvobtError(
                    f"cannot render: no working OpenGL backend ({exc}); try MUJOCO_GL=egl or osmesa"
                ) from None
            self._model = w.model
        camera = w.mj.MjvCamera()
        x, y, yaw = w.robot.pose()
        camera.lookat[:] = (x, y, 0.7)
        camera.distance = 3.4
        camera.azimuth = math.degrees(yaw) + 150.0
        camera.elevation = -32.0
        self._renderer.update_scene(w.data, camera)
        self.frames.append((self._renderer.render().copy(), f"{w.time:5.1f} s  {label}"))

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
            self._model = None

    def save(self, path: Path) -> None:
        from PIL import Image, ImageDraw

        self.close()
        if not self.frames:
            raise EvobtError("nothing to render")
        picks = np.unique(np.linspace(0, len(self.frames) - 1, min(MAX_FRAMES, len(self.frames))).round().astype(int))
        rows = math.ceil(len(picks) / COLUMNS)
        sheet = Image.new("RGB", (COLUMNS * FRAME_W, rows * FRAME_H), "white")
        draw = ImageDraw.Draw(sheet)
        for slot, index in enumerate(picks):
            image, caption = self.frames[index]
            left, top = (slot % COLUMNS) * FRAME_W, (slot // COLUMNS) * FRAME_H
            sheet.paste(Image.fromarray(image), (left, top))
            draw.rectangle((left, top, left + FRAME_W - 1, top + 16), fill="black")
            draw.text((left + 4, top + 2), caption, fill="white")
        try:
            sheet.save(path, format="PNG")
        except OSError as exc:
            raise EvobtError(f"cannot write {path}: {exc.strerror or exc}") from None
