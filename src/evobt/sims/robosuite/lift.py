"""Tiago's pick checked on robosuite's own task before any tree runs: ``Lift``.

robosuite's ``Lift`` (a cube on a table) with ``robots="Tiago"`` and its default
controllers, mended as :mod:`.patches` says. The pick's motions are those of
:mod:`.skills` (the base steps the hand in line with the cube, the hand comes down from
above, closes, lifts), scripted here without a tree; what counts is robosuite's own
verdict: ``Lift._check_success`` (the cube well above the table) and ``_check_grasp``
(both finger pads on the cube).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from evobt.sims.robosuite.load import import_robosuite
from evobt.sims.robosuite.patches import mend_tiago
from evobt.sims.robosuite.skills import ABOVE_M, PICK_SPOT
from evobt.sims.robosuite.tiago import HAND_DOWN, Tiago

CONTROL_FREQ = 10
LIFT_CHECK_M = 0.15


def _settle(tiago: Tiago, goal: np.ndarray, periods: int, tolerance: float = 0.01) -> int:
    tiago.hand_goal = (goal, HAND_DOWN)
    for period in range(periods):
        tiago.step()
        if np.linalg.norm(tiago.hand_local() - goal) < tolerance:
            return period + 1
    return periods


def scripted_lift(seed: int = 0) -> dict[str, Any]:
    """One scripted pick on ``Lift``: robosuite's success and grasp checks, and what it took."""
    rs = import_robosuite()
    env = rs.make("Lift", robots="Tiago", has_renderer=False, has_offscreen_renderer=False, use_camera_obs=False,
                  ignore_done=True, control_freq=CONTROL_FREQ, seed=seed)
    try:
        env.reset()
        mend_tiago(env.sim.model, env.robots[0])
        tiago = Tiago(env)
        start = env.sim.data.time
        for _ in range(20):  # the torso rises to reach
            tiago.step()
        cube = np.array(env.sim.data.body_xpos[env.cube_body_id])
        for _ in range(60):  # the base steps the hand in line with the cube
            ahead, left, _ = tiago.in_base_frame(cube)
            error = np.array([ahead - PICK_SPOT[0], left - PICK_SPOT[1]])
            if np.linalg.norm(error) < 0.005:
                break
            forward, side = np.clip(2.0 * error, -0.2, 0.2)
            tiago.step(base=(float(forward), float(side), 0.0))
        local = tiago.in_base_frame(cube)
        _settle(tiago, local + [0.0, 0.0, ABOVE_M], 60)
        _settle(tiago, local, 40, 0.005)
        tiago.grip = 1.0
        for _ in range(10):
            tiago.step()
        _settle(tiago, local + [0.0, 0.0, LIFT_CHECK_M], 30)
        for _ in range(5):
            tiago.step()
        gripper = env.robots[0].gripper["right"]
        return {
            "success": bool(env._check_success()),
            "grasp": bool(env._check_grasp(gripper=gripper, object_geoms=env.cube)),
            "cube_rise_m": float(env.sim.data.body_xpos[env.cube_body_id][2] - cube[2]),
            "sim_s": float(env.sim.data.time - start),
        }
    finally:
        env.close()
