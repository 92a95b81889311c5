"""Where a place sets its cube down when other cubes are at the goal already (scenario 3)."""

from __future__ import annotations

import math

from evobt.sims.mujoco.controllers import PLACE_CLEARANCE_M

SPOT_OFFSETS_M = tuple(sorted(((dx, dy) for dx in (0.0, 0.07, -0.07) for dy in (0.0, 0.07, -0.07)),
                              key=lambda offset: math.hypot(*offset)))
"""Where a place may set the cube down around its aim (base frame), nearest first: within
the goal's 0.12 m for an aim on the goal."""


def free_spot(aim: tuple[float, float], others: list[tuple[float, float]]) -> tuple[float, float]:
    """The spot nearest ``aim`` that keeps clear of the cubes seen there (``others``, base frame);
    ``aim`` itself when every spot is taken."""
    for dx, dy in SPOT_OFFSETS_M:
        spot = (aim[0] + dx, aim[1] + dy)
        if all(math.dist(spot, other) > PLACE_CLEARANCE_M for other in others):
            return spot
    return aim
