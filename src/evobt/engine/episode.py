"""The episode loop: tick the root until it settles or time runs out."""

from __future__ import annotations

from dataclasses import dataclass

from evobt.engine.nodes import Node
from evobt.engine.status import Status


@dataclass(frozen=True)
class EpisodeLimits:
    """When an episode stops (the paper: 60 ticks, 5 failures, 2 successes in a row).

    A failed root is simply ticked again until it has failed ``max_failures`` times in
    total; a succeeding root must succeed ``successes_in_a_row`` consecutive ticks.
    """

    max_ticks: int = 60
    max_failures: int = 5
    successes_in_a_row: int = 2


def run_episode(root: Node, limits: EpisodeLimits = EpisodeLimits()) -> int:
    """Tick ``root`` until a limit is reached; return the number of ticks."""
    ticks = failures = successes = 0
    while ticks < limits.max_ticks:
        status = root.tick()
        ticks += 1
        if status == Status.SUCCESS:
            successes += 1
            if successes >= limits.successes_in_a_row:
                break
        else:
            successes = 0
            if status == Status.FAILURE:
                failures += 1
                if failures >= limits.max_failures:
                    break
    return ticks
