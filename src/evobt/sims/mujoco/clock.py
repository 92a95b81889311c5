"""What a physics world of control periods does between two of them, in either simulator.

After each control period a world feeds its odometry (the base's true motion, with a
little noise) to its particle filter, and, once the filter has converged, a range scan
every :data:`SCAN_PERIOD_S`; it runs a controller for a tick's worth of periods and tells
an observer of events. evobt's MuJoCo world and robosuite's share this, so both robots'
filters see the same kind of odometry and scans.
"""

from __future__ import annotations

import math
from collections.abc import Generator

import numpy as np

from evobt.sims.mujoco.localisation import MAX_RANGE_M, SCAN_ANGLES

CONTROL_DT = 0.1
SCAN_PERIOD_S = 0.5
RANGE_NOISE_M = 0.02
SIDESTEP_M = 1e-3
"""A period's sideways motion beyond which a holonomic base's odometry reports it (a base
that only drives and turns slips sideways by less)."""
Controller = Generator[None, None, bool]


class PeriodClock:
    """Odometry and scans into ``self.filter``, controllers run by the tick, events told.

    A world using it has ``rng``, ``filter``, ``robot`` (``pose()``, ``range_scan()``),
    ``time``, ``observer``, ``_last_scan`` and ``advance()`` (one control period)."""

    def odometry(self, before: tuple[float, float, float], sideways: bool = False) -> None:
        """The motion since ``before`` into the filter; ``sideways`` for a base that can
        also step sideways (robosuite's Tiago), whose sideways steps are reported too."""
        x0, y0, yaw0 = before
        x1, y1, yaw1 = self.robot.pose()  # type: ignore[attr-defined]
        forward = (x1 - x0) * math.cos(yaw0) + (y1 - y0) * math.sin(yaw0)
        turn = math.remainder(yaw1 - yaw0, 2 * math.pi)
        odometry_forward = forward * (1.0 + self.rng.normal(0.0, 0.01))  # type: ignore[attr-defined]
        odometry_turn = turn + self.rng.normal(0.0, 0.002) * (abs(turn) + abs(forward) > 1e-4)  # type: ignore[attr-defined]
        if sideways:
            left = -(x1 - x0) * math.sin(yaw0) + (y1 - y0) * math.cos(yaw0)
            if abs(left) > SIDESTEP_M:
                self.filter.predict_side(left * (1.0 + self.rng.normal(0.0, 0.01)))  # type: ignore[attr-defined]
        self.filter.predict(odometry_forward, odometry_turn)  # type: ignore[attr-defined]
        if self.filter.converged and self.time - self._last_scan >= SCAN_PERIOD_S:  # type: ignore[attr-defined]
            self._last_scan = self.time  # type: ignore[attr-defined]
            self.filter.correct(self.scan())  # type: ignore[attr-defined]

    def scan(self) -> np.ndarray:
        ranges = self.robot.range_scan(SCAN_ANGLES, MAX_RANGE_M)  # type: ignore[attr-defined]
        return np.minimum(ranges + self.rng.normal(0.0, RANGE_NOISE_M, len(ranges)), MAX_RANGE_M)  # type: ignore[attr-defined]

    def run(self, controller: Controller, seconds: float) -> bool | None:
        """Drive ``controller`` for up to ``seconds``; its result, or None if still running."""
        end = self.time + seconds - 1e-9  # type: ignore[attr-defined]
        while self.time < end:  # type: ignore[attr-defined]
            try:
                next(controller)
            except StopIteration as finished:
                return bool(finished.value)
            self.advance()  # type: ignore[attr-defined]
        return None

    def notify(self, label: str) -> None:
        if self.observer is not None:  # type: ignore[attr-defined]
            self.observer(label)  # type: ignore[attr-defined]
