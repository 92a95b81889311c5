"""When a physics world's task is done: every cube resting on the place table at the goal,
nothing held. The same test in evobt's MuJoCo world and in robosuite's."""

from __future__ import annotations

import math

from evobt.sims.mujoco.scene import CUBE_HALF_M, TABLE_TOP_M
from evobt.tasks.pickplace import world as spec

GOAL_TOLERANCE_M = 0.12


class CubesAtGoal:
    """``cube_at_goal`` and ``task_done`` for a world with ``cubes``, ``cube_position()`` and
    ``held_cube()``."""

    def cube_at_goal(self, cube: int) -> bool:
        if cube >= len(self.cubes):  # type: ignore[attr-defined]
            return False
        position = self.cube_position(cube)  # type: ignore[attr-defined]
        gx, gy, _ = spec.CUBE_GOAL
        resting = abs(position[2] - (TABLE_TOP_M + CUBE_HALF_M)) < 0.01
        return resting and math.hypot(position[0] - gx, position[1] - gy) < GOAL_TOLERANCE_M

    def task_done(self) -> bool:
        return self.held_cube() is None and all(  # type: ignore[attr-defined]
            self.cube_at_goal(k) for k in range(len(self.cubes))  # type: ignore[attr-defined]
        )
