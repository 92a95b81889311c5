"""A one-line progress bar on the terminal: generation, episodes, the search's status, time left."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """Redraws at most ten times a second; silent when not on a terminal.

    A run ends at its generation limit or its episode budget, whichever comes first, so
    the bar shows the larger of the two fractions done.
    """

    def __init__(
        self, total_generations: int, enabled: bool, stream: TextIO = sys.stderr, episode_budget: int = 0
    ) -> None:
        self.total = total_generations
        self.budget = episode_budget
        self.stream = stream
        self.enabled = enabled and stream.isatty()
        self._last_draw = 0.0
        self._started = time.monotonic()
        self._start: float | None = None

    def update(self, generation: int, episodes: int, status: str, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        done = generation + 1
        fraction = min(1.0, max(done / self.total, episodes / self.budget if self.budget else 0.0))
        if self._start is None:
            self._start = fraction
        if not force and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        width = 24
        filled = int(fraction * width)
        bar = "█" * filled + "·" * (width - filled)
        eta = ""
        if fraction > self._start and fraction < 1.0:
            seconds = (now - self._started) / (fraction - self._start) * (1.0 - fraction)
            eta = f" {seconds:5.0f}s left"
        self.stream.write(f"\r{bar} gen {done}  episodes {episodes:,}  {status}{eta}\033[K")
        self.stream.flush()

    def stage(self, text: str) -> None:
        """Show what the run does after its generations (the final choice), on the same line."""
        if self.enabled:
            self.stream.write(f"\r{text}\033[K")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.stream.write("\n")
            self.stream.flush()
