"""Tiago as robosuite ships it, seen from a skill: one command a control period, and its sensors.

The ``BASIC`` composite controller takes a 20-number action, made here part by part with
the robot's own ``create_action_vector``:

- ``right``, ``left``: operational-space (OSC_POSE) deltas in the arm's base frame,
  each in [-1, 1] for 5 cm and 0.5 rad a period;
- ``torso``: the lift's height in metres (absolute; 0 lowers it fully);
- ``head``: pan and tilt in radians (absolute);
- ``base``: velocities (x, y, yaw) in [-1, 1] for 1 m/s and 1.5 rad/s, in the base's
  frame at the start of the episode (see :func:`base_command`);
- ``right_gripper``, ``left_gripper``: -1 opens, +1 closes.

Tiago's right hand does every manipulation here; the left arm keeps its start pose.
"""

from __future__ import annotations

import math
from typing import Any

import mujoco
import numpy as np

from evobt.sims.mujoco.clock import CONTROL_DT

TORSO_M = 0.35
"""The lift raised fully: the right hand reaches a cube on a 0.84 m table from above."""
BASE_SPEED_MS = 1.0
BASE_TURN_RADS = 1.5
BASE_ACCEL_MS2 = 0.5
BASE_TURN_ACCEL_RADS2 = 1.0
"""How fast the base's commanded velocities may change. robosuite's base actuators reach a
new velocity within a physics step; at that acceleration a turn started with a cube in
the gripper shakes it out of the pads' friction hold, so commands are ramped as a real
base's drive limits them."""
ARM_STEP_M = 0.05
ARM_STEP_RAD = 0.5
LIDAR_HEIGHT_M = 0.81
"""Inside the tables' tops (0.7875 to 0.8375 m) and below the walls' and obstacles' tops,
so a scan meets what the filter's map holds and passes over the cubes."""
CAMERA_CLEARANCE_M = 0.08
"""The head's collision shape reaches 3 cm in front of its camera: view rays start beyond it."""
STATIC_RAY_GROUP = 3
"""The geom group the room's fixed shapes are given, so the range scan sees only them."""
FIXED_SHAPES = np.array([group == STATIC_RAY_GROUP for group in range(6)], dtype=np.uint8)
"""The geom groups a range ray meets: the room's fixed shapes only."""
IN_VIEW = np.array([group in (0, STATIC_RAY_GROUP) for group in range(6)], dtype=np.uint8)
"""The geom groups a camera ray meets: every collision shape (group 0) and the fixed ones."""


HAND_DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
"""The hand pointing at the floor, its fingers closing along the base's forward axis."""
ARM_POSES: dict[str, tuple[float, float, float]] = {
    "tuck": (0.43, -0.37, 1.22),
    "stretch": (0.55, -0.22, 1.00),
    "all_up": (0.55, -0.22, 1.12),
    "all_down": (0.45, -0.22, 0.72),
}
"""The state machine's arm configurations, as the right hand's place in the base's frame
(torso raised). Tucked is Tiago's home pose as robosuite ships it, hand turned as it
starts; the others point the hand down, where a 6-joint arm reaches that well (the
hand comes within 2 cm in 2 s; nearer the body than 0.5 m ahead it does not)."""

def yaw_of(matrix: np.ndarray) -> float:
    return math.atan2(matrix[1, 0], matrix[0, 0])


def rotate(x: float, y: float, angle: float) -> tuple[float, float]:
    c, s = math.cos(angle), math.sin(angle)
    return c * x - s * y, s * x + c * y


class Tiago:
    """One robosuite Tiago: the targets it holds, a control period's step, and its sensors."""

    def __init__(self, env: Any) -> None:
        self.env = env
        self.robot = env.robots[0]
        self.sim = env.sim
        self.torso = TORSO_M
        self.head = np.array([0.0, 0.0])
        self.grip = -1.0
        self.base_velocity = (0.0, 0.0, 0.0)
        """The base's command of the last period (forward, left, turn), which the next ramps from."""
        self.hand_goal: tuple[np.ndarray, np.ndarray] | None = None
        """Where the right hand is held, in the base's frame (position, rotation): the arm
        servos to it every period, so it moves with the base and a loaded arm does not sag."""
        base = self.robot.composite_controller.part_controllers["base"]
        self._base_controller = base
        self._start_yaw = yaw_of(base.init_ori)
        self._centre = self.sim.model.site_name2id(self.robot.robot_model.base.correct_naming("center"))
        self.camera = self.sim.model.camera_name2id("robot0_robotview")
        self._head_tilt = self.sim.model.get_joint_qpos_addr("robot0_head_2_joint")
        yaw_joint = self.sim.model.joint_name2id(self.robot.robot_model.base.correct_naming("joint_mobile_yaw"))
        anchor = self.sim.data._data.xanchor[yaw_joint]
        x, y, _ = self.pose()
        self.offset = math.hypot(x - anchor[0], y - anchor[1])
        left_hand = self.in_base_frame(self.hand("left"))
        torso = self.sim.model.get_joint_qpos_addr("robot0_torso_lift_joint")
        left_hand[2] += TORSO_M - float(self.sim.data.qpos[torso])
        self.left_home = (left_hand, self.hand_rotation_local("left"))
        """The left hand's home pose, which it is held at (left free, it drifts into the head camera's view)."""

    # ----- commands -----

    def step(self, base: tuple[float, float, float] = (0.0, 0.0, 0.0), ramp: bool = True) -> None:
        """One control period: the base moves (forward, left, turn rate, in its current
        frame, m/s and rad/s) as told, reached at the ramp's rates (:data:`BASE_ACCEL_MS2`),
        the right hand servos to :attr:`hand_goal`. ``ramp=False`` sends the command as it
        is (to measure the base's own answer)."""
        self.base_velocity = ramped(self.base_velocity, base) if ramp else base
        parts: dict[str, np.ndarray] = {
            "torso": np.array([self.torso]),
            "head": self.head.copy(),
            "right_gripper": np.array([self.grip]),
            "left_gripper": np.array([-1.0]),
            "base": self.base_command(*self.base_velocity),
        }
        if self.hand_goal is not None:
            parts["right"] = self.arm_towards(*self.hand_goal)
        parts["left"] = self.arm_towards(*self.left_home, arm="left")
        self.env.step(self.robot.create_action_vector(parts))

    def base_command(self, forward: float, left: float, turn: float) -> np.ndarray:
        """The base's part of an action that moves its centre (forward, left) in its current
        frame while turning about that centre.

        The base turns about its yaw joint, :attr:`offset` behind the centre, so the joint
        side-steps to keep the centre in place. The slide joints move in the base's frame
        at the start; the controller turns the command by minus the base's turn since then
        where it means plus (see :mod:`.patches`), so the command is turned by twice that
        turn first."""
        turned = self.pose()[2] - self._start_yaw
        x, y = rotate(forward / BASE_SPEED_MS, (left - self.offset * turn) / BASE_SPEED_MS, 2.0 * turned)
        return np.clip(np.array([x, y, turn / BASE_TURN_RADS]), -1.0, 1.0)

    def arm_towards(self, position: np.ndarray, rotation: np.ndarray, gain: float = 10.0,
                    arm: str = "right") -> np.ndarray:
        """An OSC delta that moves a hand toward a pose in the base's frame (ahead, left,
        height above the floor; rotation relative to the base)."""
        x, y, yaw = self.pose()
        ahead, left = rotate(position[0], position[1], yaw)
        target = np.array([x + ahead, y + left, position[2]])
        c, s = math.cos(yaw), math.sin(yaw)
        turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        _, frame = self.robot.composite_controller.get_controller_base_pose(arm)
        action = np.zeros(6)
        action[:3] = np.clip(gain * (frame.T @ (target - self.hand(arm))), -1.0, 1.0)
        error = rotation_vector(turn @ rotation @ self.hand_rotation(arm).T)
        action[3:] = np.clip(2.0 * (frame.T @ error), -1.0, 1.0)
        return action

    def hand_local(self) -> np.ndarray:
        """The right hand's position in the base's frame (ahead, left, height)."""
        return self.in_base_frame(self.hand())

    # ----- the body's state -----

    def pose(self) -> tuple[float, float, float]:
        position = self.sim.data.site_xpos[self._centre]
        return float(position[0]), float(position[1]), yaw_of(self.sim.data.site_xmat[self._centre].reshape(3, 3))

    def hand(self, arm: str = "right") -> np.ndarray:
        return np.array(self.sim.data.site_xpos[self.robot.eef_site_id[arm]])

    def hand_rotation(self, arm: str = "right") -> np.ndarray:
        return np.array(self.sim.data.site_xmat[self.robot.eef_site_id[arm]]).reshape(3, 3)

    def hand_rotation_local(self, arm: str = "right") -> np.ndarray:
        """A hand's rotation relative to the base."""
        yaw = self.pose()[2]
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]]) @ self.hand_rotation(arm)

    def in_base_frame(self, point: np.ndarray) -> np.ndarray:
        x, y, yaw = self.pose()
        ahead, left = rotate(point[0] - x, point[1] - y, -yaw)
        return np.array([ahead, left, point[2]])

    def head_tilt(self) -> float:
        return float(self.sim.data.qpos[self._head_tilt])

    # ----- sensors -----

    def range_scan(self, angles: np.ndarray, max_range: float) -> np.ndarray:
        """Distances along ``angles`` (radians, base frame) to the room's fixed shapes."""
        mj = self.sim.model._model, self.sim.data._data
        x, y, yaw = self.pose()
        origin = np.array([x, y, LIDAR_HEIGHT_M])
        hit = np.zeros(1, dtype=np.int32)
        ranges = np.full(len(angles), max_range)
        for index, angle in enumerate(angles):
            direction = np.array([math.cos(yaw + angle), math.sin(yaw + angle), 0.0])
            distance = mujoco.mj_ray(*mj, origin, direction, FIXED_SHAPES, 1, -1, hit)
            if 0 <= distance < max_range:
                ranges[index] = distance
        return ranges

    def sees(self, point: np.ndarray, geoms: set[int], max_range: float = 2.5) -> bool:
        """Whether ``point`` of a body made of ``geoms`` is in the head camera's view, and the
        first thing a ray from the camera meets on its way there."""
        position = np.array(self.sim.data.cam_xpos[self.camera])
        frame = np.array(self.sim.data.cam_xmat[self.camera]).reshape(3, 3)
        local = frame.T @ (np.asarray(point) - position)
        depth = -local[2]
        if depth <= 0.05 or depth > max_range:
            return False
        half = math.tan(math.radians(float(self.sim.model.cam_fovy[self.camera])) / 2)
        if abs(local[1]) > half * depth or abs(local[0]) > half * depth * 4 / 3:
            return False
        hit = np.zeros(1, dtype=np.int32)
        ray = np.asarray(point) - position
        start = position + CAMERA_CLEARANCE_M * ray / np.linalg.norm(ray)  # out of the head's own shape
        mujoco.mj_ray(self.sim.model._model, self.sim.data._data, start, ray, IN_VIEW, 1, -1, hit)
        return int(hit[0]) in geoms


def ramped(current: tuple[float, float, float], wanted: tuple[float, float, float]) -> tuple[float, float, float]:
    """The base's next command: ``wanted``, or as near it as a period's ramp allows."""
    limits = (BASE_ACCEL_MS2 * CONTROL_DT, BASE_ACCEL_MS2 * CONTROL_DT, BASE_TURN_ACCEL_RADS2 * CONTROL_DT)
    return tuple(now + float(np.clip(goal - now, -limit, limit))  # type: ignore[return-value]
                 for now, goal, limit in zip(current, wanted, limits, strict=True))


def rotation_vector(matrix: np.ndarray) -> np.ndarray:
    """The axis times angle of a rotation matrix."""
    cosine = max(-1.0, min(1.0, (np.trace(matrix) - 1.0) / 2.0))
    angle = math.acos(cosine)
    if angle < 1e-9:
        return np.zeros(3)
    axis = np.array([matrix[2, 1] - matrix[1, 2], matrix[0, 2] - matrix[2, 0], matrix[1, 0] - matrix[0, 1]])
    if math.sin(angle) < 1e-6:  # half a turn: the axis from the matrix's symmetric part
        axis = np.sqrt(np.maximum(np.diag(matrix) + 1.0, 0.0) / 2.0)
        return axis * angle
    return axis / (2.0 * math.sin(angle)) * angle
