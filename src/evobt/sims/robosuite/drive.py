"""How Tiago's base answers its commands: the measurement behind :mod:`.patches`.

From the spawn pose, in the paper's map: 2 s forward at 0.3 m/s, 2 s turning at
0.8 rad/s, then 1 s forward again, with the mends or without. It reports how far the
base went, how far it turned, how far its centre drifted while it turned (it should turn
about its centre), and the angle between the last drive and the base's heading (the
controller's turned command, which :meth:`.tiago.Tiago.base_command` cancels). The
commands are sent unramped: this is the base's own answer, not the skills' ramp.
"""

from __future__ import annotations

import math

from evobt.sims.robosuite.arena import PaperMapEnv
from evobt.sims.robosuite.tiago import Tiago

FORWARD_MS, TURN_RADS = 0.3, 0.8
PERIODS_PER_S = 10


def drive_check(mend: bool) -> dict[str, float]:
    env = PaperMapEnv([0], mend=mend)
    try:
        env.reset()
        tiago = Tiago(env)
        x0, y0, yaw0 = tiago.pose()
        for _ in range(2 * PERIODS_PER_S):
            tiago.step(base=(FORWARD_MS, 0.0, 0.0), ramp=False)
        x1, y1, yaw1 = tiago.pose()
        for _ in range(2 * PERIODS_PER_S):
            tiago.step(base=(0.0, 0.0, TURN_RADS), ramp=False)
        x2, y2, yaw2 = tiago.pose()
        for _ in range(PERIODS_PER_S):
            tiago.step(base=(FORWARD_MS, 0.0, 0.0), ramp=False)
        x3, y3, _ = tiago.pose()
        direction = math.atan2(y3 - y2, x3 - x2)
        return {
            "forward_m": math.hypot(x1 - x0, y1 - y0),
            "turned_rad": abs(math.remainder(yaw2 - yaw1, 2 * math.pi)),
            "drift_while_turning_m": math.hypot(x2 - x1, y2 - y1),
            "second_forward_m": math.hypot(x3 - x2, y3 - y2),
            "drive_off_heading_rad": abs(math.remainder(direction - yaw2, 2 * math.pi)),
        }
    finally:
        env.close()
