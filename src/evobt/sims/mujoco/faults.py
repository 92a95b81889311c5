"""The spec's fault levels, injected into the physics one action at a time.

Each action draws one failure number ``p`` from the episode's stream when its controller
starts, and compares it with the level's probability exactly as the state machine does,
so a level means the same in both simulators. What a fault *does* is physical:

- localise: the range sensor is blinded by glare during the sweep, so the filter does
  not converge;
- pick: the gripper's force limit drops, so the cube slips out while it is lifted;
- place: the gripper jams and does not open;
- move: a held cube is released as the base sets off (drop), and/or the odometry
  glitches half-way so the estimate jumps and the filter loses track (lost).

Other faults are not injected but emerge: a filter that settles on a wrong pose, a base
that stops short against an obstacle, a cube that lands askew and cannot be grasped.
"""

from __future__ import annotations

from dataclasses import dataclass

from evobt.rng import RandomStream
from evobt.tasks.pickplace.faults import FaultLevel


@dataclass(frozen=True)
class MoveFaults:
    drop: bool
    lost: bool


class FaultInjector:
    """Draws, per action, whether the level's fault happens this time."""

    def __init__(self, level: FaultLevel, stream: RandomStream) -> None:
        self.level = level
        self.stream = stream
        self.injected: list[str] = []
        self.failure_sum = 0.0
        """The probabilities of the injected faults, added up as the state machine adds them
        (what the fitness weighs by delta)."""

    def _draw(self, probability: float, name: str) -> bool:
        happens = self.stream.random() < probability
        if happens:
            self.injected.append(name)
            self.failure_sum += probability
        return happens

    def localise(self) -> bool:
        return self._draw(self.level.locfail, "glare")

    def pick(self) -> bool:
        return self._draw(self.level.pickfail, "slip")

    def place(self) -> bool:
        return self._draw(self.level.placefail, "jam")

    def move(self, holding: bool, safe: bool) -> MoveFaults:
        """The state machine's split of one draw into drop and lost (spec section 4)."""
        p = 1.0 if safe else self.stream.random()
        drop = self.level.drop if holding else 0.0
        lost = self.level.lost
        if p < drop * lost:
            faults = MoveFaults(True, True)
            self.failure_sum += drop * lost
        elif p - drop * lost < (1.0 - lost) * drop:
            faults = MoveFaults(True, False)
            self.failure_sum += (1.0 - lost) * drop
        elif p - drop < lost * (1.0 - drop):
            faults = MoveFaults(False, True)
            self.failure_sum += lost * (1.0 - drop)
        else:
            faults = MoveFaults(False, False)
        if faults.drop:
            self.injected.append("drop")
        if faults.lost:
            self.injected.append("lost")
        return faults
