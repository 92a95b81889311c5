"""A one-line progress bar on the terminal: generation, episodes, the search's status, time left."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Redraws at most ten times a second; silent when not on a terminal."""

    def __init__(self, total_generations: int, enabled: bool, stream: TextIO = sys.stderr) -> None:
        self.total = total_generations
        self.stream = stream
        self.enabled = enabled and stream.isatty()
        self._last_draw = 0.0
        self._started = time.monotonic()
        self._start_generation: int | None = None

    def update(self, generation: int, episodes: int, status: str, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if self._start_generation is None:
            self._start_generation = generation
        if not force and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        done = generation + 1
        fraction = min(1.0, done / self.total)
        width = 24
        filled = int(fraction * width)
        bar = "█" * filled + "·" * (width - filled)
        made = done - self._start_generation
        eta = ""
        if made > 0 and done < self.total:
            seconds = (now - self._started) / made * (self.total - done)
            eta = f" {seconds:5.0f}s left"
        self.stream.write(
            f"\r{bar} gen {done}/{self.total}  episodes {episodes:,}  {status}{eta}   "
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
