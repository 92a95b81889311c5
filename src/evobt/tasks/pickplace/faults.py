"""Fault levels: how likely each action is to fail (the paper's Table III)."""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from evobt.errors import EvobtError


@dataclass(frozen=True)
class FaultLevel:
    """Failure probabilities of the state machine's transitions.

    ``drop`` and ``lost`` apply to normal moves (dropping a held cube, losing the
    localisation); safe moves never fail once the robot is ready.
    """

    name: str
    locfail: float = 0.0
    pickfail: float = 0.0
    placefail: float = 0.0
    drop: float = 0.0
    lost: float = 0.0

    def __post_init__(self) -> None:
        for field in fields(self):
            if field.name == "name":
                continue
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise EvobtError(f"fault probability {field.name} must be a number, not {value!r}")
            if not math.isfinite(value) or not 0.0 <= value <= 1.0:
                raise EvobtError(f"fault probability {field.name}={value} is outside [0, 1]")
            object.__setattr__(self, field.name, float(value))


FAULT_LEVELS: dict[str, FaultLevel] = {
    level.name: level
    for level in (
        FaultLevel("deterministic"),
        FaultLevel("stoch1", lost=0.1),
        FaultLevel("stoch2", drop=0.05, lost=0.1),
        FaultLevel("stoch3", locfail=0.2, pickfail=0.2, placefail=0.1, drop=0.05, lost=0.1),
        FaultLevel("stoch4", locfail=0.3, pickfail=0.4, placefail=0.2, drop=0.1, lost=0.2),
        FaultLevel("safety", locfail=0.2, pickfail=0.2, placefail=0.1, drop=0.2, lost=0.4),
    )
}


def fault_level(name: str) -> FaultLevel:
    try:
        return FAULT_LEVELS[name]
    except KeyError:
        known = ", ".join(FAULT_LEVELS)
        raise EvobtError(f"unknown fault level {name!r}; known levels: {known}") from None
