"""Tiago's skills in robosuite, as generators over control periods (see :mod:`.world`).

Localisation, navigation and the head are evobt's MuJoCo controllers, unchanged: they
drive the base and read the particle filter, and robosuite's world offers what they read.
The arm's skills are Tiago's own, on its shipped operational-space controller: the right
hand is moved to poses in the base's frame, pointing down, and a grasp holds by friction
alone (robosuite's Robotiq gripper), judged by robosuite's own grasp check.

Tiago's right hand works beside its body, not in front of it: it reaches a cube on the
table at (0.55, -0.22) in the base's frame, where the spec puts the cube straight ahead.
So a pick or a place first steps the (holonomic) base sideways to line the hand up, and
steps back once done, so the robot stands where it stood and a move that follows plans
from there.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from evobt.sims.mujoco.clock import Controller
from evobt.sims.mujoco.controllers import (
    PICK_TURN_RAD,
    at_pose,
    cube_in_base_frame,
    cube_in_view,
    head_to,
    localise,
    navigate,
    partly_seen,
    periods,
)
from evobt.sims.mujoco.robot import ArmPose
from evobt.sims.mujoco.scene import CUBE_HALF_M, TABLE_TOP_M
from evobt.sims.robosuite.spots import free_spot
from evobt.sims.robosuite.tiago import ARM_POSES, FIXED_SHAPES, HAND_DOWN, rotate
from evobt.sims.robosuite.world import RobosuiteWorld
from evobt.tasks.pickplace import world as spec

__all__ = ["arm_to", "head_to", "localise", "navigate", "near_pose", "pick", "place"]

PICK_SPOT = (0.55, -0.22)
ARM_SPEED_MS = 0.25
REACHED_M = 0.03
LINE_UP_M = 0.01
ABOVE_M = 0.12
LIFT_M = 0.1
SURFACE_M = 0.3
GOAL_IN_VIEW_M = 0.25


NEAR_POSE_M = 0.35
"""A move still counts as done this near its pose: a pick or place steps the base up to
0.3 m sideways and back, and the estimate drifts a little on the way."""


def near_pose(w: RobosuiteWorld, target: tuple[float, float], yaw: float) -> bool:
    return at_pose(w, target, yaw, NEAR_POSE_M, PICK_TURN_RAD)  # type: ignore[arg-type]


def _hand_path(w: RobosuiteWorld, goal: tuple[float, float, float], settle_s: float = 3.0,
               rotation: np.ndarray = HAND_DOWN) -> Controller:
    """Move the hand in a straight line to ``goal`` (base frame) at :data:`ARM_SPEED_MS`;
    True once it is within :data:`REACHED_M` of it."""
    tiago = w.tiago
    start = tiago.hand_local()
    target = np.array(goal)
    steps = periods(max(0.3, float(np.linalg.norm(target - start)) / ARM_SPEED_MS))
    for k in steps:
        tiago.hand_goal = (start + (target - start) * (k + 1) / len(steps), rotation)
        yield
    for _ in periods(settle_s):
        if np.linalg.norm(tiago.hand_local() - target) < REACHED_M:
            return True
        yield
    return bool(np.linalg.norm(tiago.hand_local() - target) < REACHED_M)


def arm_to(w: RobosuiteWorld, target: ArmPose, name: str) -> Controller:
    """A named arm configuration (``target`` is MuJoCo's; Tiago's are :data:`ARM_POSES`):
    the gripper opens first, so a held cube is let go."""
    del target
    w.open_gripper()
    w.grasped = None
    w.arm_mode = None
    for _ in periods(0.3):
        yield
    x, y, z = w.tiago.hand_local()
    goal = ARM_POSES[name]
    rotation = w.hand_rotation(name)
    if z < goal[2]:  # rise first, then reach, so the hand never sweeps through a table
        yield from _hand_path(w, (x, y, goal[2]), 0.0, rotation)
    else:
        yield from _hand_path(w, (goal[0], goal[1], z), 0.0, rotation)
    reached = yield from _hand_path(w, goal, rotation=rotation)
    w.arm_mode = name if reached else None
    return reached


def _shift_by(w: RobosuiteWorld, ahead: float, left: float) -> Controller:
    """Step the base (ahead, left) in its own frame at the start, without turning."""
    x0, y0, yaw = w.robot.pose()
    gx, gy = rotate(ahead, left, yaw)
    for _ in periods(4.0):
        x, y, heading = w.robot.pose()
        ex, ey = rotate(x0 + gx - x, y0 + gy - y, -heading)
        if math.hypot(ex, ey) < LINE_UP_M / 2:
            return True
        w.robot.shift(float(np.clip(2.0 * ex, -0.2, 0.2)), float(np.clip(2.0 * ey, -0.2, 0.2)))
        yield
    return False


def pick(w: RobosuiteWorld, slip: bool) -> Controller:
    """See a cube, line the hand up, reach down, close, lift; success if robosuite's grasp
    check holds with the cube lifted. A slip (the fault level's) loosens the grip as it lifts."""
    if not w.arm_tucked():
        yield
        return False
    for _ in periods(0.5):
        yield
    cube = cube_in_view(w)  # type: ignore[arg-type]
    if cube is None:
        return False
    ahead, left, height = cube_in_base_frame(w, cube)  # type: ignore[arg-type]
    shift = (ahead - PICK_SPOT[0], left - PICK_SPOT[1])
    yield from _shift_by(w, *shift)
    ahead, left, height = cube_in_base_frame(w, cube)  # type: ignore[arg-type]
    w.open_gripper()
    yield from _hand_path(w, (ahead, left, height + ABOVE_M))
    yield from _hand_path(w, (ahead, left, height))
    w.tiago.grip = 1.0
    for _ in periods(0.8):
        yield
    if slip:
        w.tiago.grip = -0.2
    yield from _hand_path(w, (ahead, left, height + LIFT_M), 1.0)
    held = w.cube_position(cube)[2] > TABLE_TOP_M + CUBE_HALF_M + LIFT_M / 2 and w.grasping(cube)
    back = True
    if not held:
        w.open_gripper()
        yield from _hand_path(w, (ahead, left, height + ABOVE_M), 0.0)
        back = yield from _hand_path(w, ARM_POSES["tuck"], rotation=w.home_rotation)
    yield from _shift_by(w, -shift[0], -shift[1])
    # what the leaves read changes only now, at the end: changed mid-way, a `have_block?` or
    # `tuck` before the pick would stop ticking it, and its flag would stay raised
    w.grasped = cube if held else None
    w.arm_mode = "pick" if held else ("tuck" if back else None)
    return held


def _surface_below(w: RobosuiteWorld, cube: int) -> float:
    """Free drop under the held cube to the room's fixed shapes (a table, else the floor)."""
    position = w.cube_position(cube)
    hit = np.zeros(1, dtype=np.int32)
    distance = mujoco.mj_ray(w.model, w.data, position, np.array([0.0, 0.0, -1.0]), FIXED_SHAPES, 1, -1, hit)
    return float(position[2]) if distance < 0 else distance - CUBE_HALF_M


def place(w: RobosuiteWorld, jam: bool) -> Controller:
    """Line the held cube up with the goal as the robot believes it lies (or keep it where it
    is, away from the goal), beside the cubes the head camera sees there, lower it onto the
    surface below, open, rise, step back. A jam (the fault level's) keeps the gripper shut."""
    cube = w.held_cube()
    if cube is None or not w.head_down():
        yield
        return False
    drop = _surface_below(w, cube)
    if drop > SURFACE_M:
        yield
        return False
    hand = w.tiago.hand_local()
    gx, gy, _ = spec.CUBE_GOAL
    ex, ey, eyaw = w.filter.estimate()
    goal = rotate(gx - ex, gy - ey, -eyaw)
    cube_local = w.tiago.in_base_frame(w.cube_position(cube))
    aim = goal if math.dist(goal, cube_local[:2]) < GOAL_IN_VIEW_M else (float(cube_local[0]), float(cube_local[1]))
    seen = [w.tiago.in_base_frame(w.cube_position(k)) for k in w.cubes
            if k != cube and partly_seen(w, k, w.cube_position(k))]  # type: ignore[arg-type]
    aim = free_spot(aim, [(float(p[0]), float(p[1])) for p in seen])
    shift = (aim[0] - cube_local[0], aim[1] - cube_local[1])
    yield from _shift_by(w, *shift)
    yield from _hand_path(w, (hand[0], hand[1], hand[2] - drop + 0.004))
    if not jam:
        w.open_gripper()
    for _ in periods(0.6):
        yield
    released = not w.grasping(cube)
    yield from _hand_path(w, (hand[0], hand[1], hand[2] - drop + 0.064 if released else hand[2]), 0.3)
    yield from _shift_by(w, -shift[0], -shift[1])
    if released:  # at the end, as a pick's
        w.grasped = None
        w.arm_mode = "place"
    return released and w.held_cube() is None
