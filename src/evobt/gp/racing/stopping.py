"""When the racing search is done: its best tree has stopped improving for long enough.

The record is the best mean among the hall of fame's trees that have run their whole race
(``race_max`` episodes; one where nothing fails), so a lucky newcomer cannot set it. It is
beaten only by a mean above it by more than the half width of its 95 % interval (and by
at least :data:`IMPROVEMENT` of it): a tree that is better by
noise alone does not count as progress. The search stops evolving once the episodes
spent since the record was last beaten reach ``stop_patience`` times the episodes spent
before, and the record has stood for ``stop_min_generations`` generations. With patience
1 a run spends at most twice what it took to find its best tree, whatever the task
costs; the generations give a young search (whose first record comes after one race) the
time for its islands to restart at least once. The rule reads episode and generation
counts only, so a run stops at the same generation on any machine.

It applies where actions can fail. Where nothing fails a tree costs one episode, so a
whole run is cheap, and there the last gains come late: in scenario 1 the default search
holds a tree of -15.5 after 60 generations and finds the -15.0 one (three edits away)
after 2700 to 4600; the rule would stop it long before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

IMPROVEMENT = 0.01
"""The relative gain that counts as progress (not noise): of a record, or of an island's best."""


@dataclass
class Record:
    """The best whole-raced mean, its interval's half width, and the episodes spent and the
    generation when it was set."""

    mean: float = -math.inf
    half_width: float = 0.0
    episodes: int = 0
    generation: int = 0

    def beaten_by(self, mean: float) -> bool:
        if self.mean == -math.inf:
            return mean > self.mean
        return mean > self.mean + max(self.half_width, IMPROVEMENT * abs(self.mean))

    def offer(self, mean: float, half_width: float, episodes: int, generation: int) -> None:
        """A whole-raced tree's mean: the new record if it beats this one."""
        if self.beaten_by(mean):
            self.mean, self.half_width, self.episodes, self.generation = mean, half_width, episodes, generation

    def stalled(self, episodes: int, generation: int, patience: float, min_generations: int) -> bool:
        """Whether, with ``episodes`` spent by ``generation``, the record has stood for long enough."""
        return (
            patience > 0
            and self.mean > -math.inf
            and generation - self.generation >= min_generations
            and episodes - self.episodes >= patience * self.episodes
        )

    def stands_until(self, patience: float, min_generations: int) -> str:
        """When the search stops unless the record is beaten, in words."""
        return f"{math.ceil(self.episodes * (1 + patience)):,} ep and generation {self.generation + min_generations}"

    def to_dict(self) -> dict[str, Any]:
        return {"mean": None if self.mean == -math.inf else self.mean, "half_width": self.half_width,
                "episodes": self.episodes, "generation": self.generation}

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None) -> Record:
        if not data:
            return cls()
        mean = -math.inf if data["mean"] is None else float(data["mean"])
        return cls(mean, float(data["half_width"]), int(data["episodes"]), int(data["generation"]))
