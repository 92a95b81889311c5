"""What a pick-and-place score depends on besides the tree: scenario, faults, delta."""

from __future__ import annotations

import math
from dataclasses import dataclass

from evobt.errors import EvobtError
from evobt.tasks.pickplace.episode import SCENARIOS
from evobt.tasks.pickplace.faults import FaultLevel, fault_level


@dataclass(frozen=True)
class PickPlaceSettings:
    scenario: int = 1
    faults: FaultLevel = fault_level("deterministic")
    delta: float = 0.0

    def __post_init__(self) -> None:
        if isinstance(self.scenario, bool) or self.scenario not in SCENARIOS:
            raise EvobtError(f"scenario must be 1, 2 or 3, not {self.scenario!r}")
        if isinstance(self.delta, bool) or not isinstance(self.delta, (int, float)) or not math.isfinite(self.delta):
            raise EvobtError(f"delta must be a finite number, not {self.delta!r}")
        if self.delta < 0:
            raise EvobtError(f"delta must not be negative, not {self.delta}")
        object.__setattr__(self, "delta", float(self.delta))

    @classmethod
    def of(cls, scenario: int = 1, faults: str | FaultLevel = "deterministic", delta: float = 0.0) -> PickPlaceSettings:
        level = faults if isinstance(faults, FaultLevel) else fault_level(faults)
        return cls(scenario, level, delta)
