"""The mobile manipulator: its MJCF and a thin handle on its joints, actuators and sensors.

A planar base (world x and y slides and a yaw hinge, driven as a differential drive by
velocity actuators), a torso with a head that tilts a camera, and a prismatic arm (lift
and reach, like a telescoping mast arm) ending in a two-finger parallel gripper whose
pads hold a cube only by contact and friction. Robot geoms are in group 1 so range rays,
which see only the static world (group 0), ignore them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

ROBOT_GROUP = 1
BASE_RADIUS_M = 0.25
SENSOR_HEIGHT_M = 0.3
GRASP_OFFSET_M = 0.21
"""Forward distance from the base centre to the grasp point when the reach joint is 0."""
HEAD_UP_RAD = 0.0
HEAD_DOWN_RAD = 0.75
FINGER_OPEN_M = 0.06
FINGER_CLOSED_M = 0.0
GRIP_FORCE_N = 6.0
CAMERA_FOVY_DEG = 50.0


@dataclass(frozen=True)
class ArmPose:
    lift: float
    reach: float

    def near(self, other: ArmPose, tolerance: float = 0.03) -> bool:
        return abs(self.lift - other.lift) < tolerance and abs(self.reach - other.reach) < tolerance


TUCKED = ArmPose(0.70, 0.0)
STRETCHED = ArmPose(0.70, 0.55)
ALL_UP = ArmPose(1.15, 0.15)
ALL_DOWN = ArmPose(0.45, 0.15)


def robot_body_xml() -> str:
    g = ROBOT_GROUP
    link = f'contype="2" conaffinity="1" group="{g}"'
    pad = f'contype="2" conaffinity="1" group="{g}" condim="4" friction="1.2 0.02 0.001" rgba="0.2 0.2 0.2 1"'
    return f"""<body name="base" pos="0 0 0">
      <joint name="base_x" type="slide" axis="1 0 0"/>
      <joint name="base_y" type="slide" axis="0 1 0"/>
      <joint name="base_yaw" type="hinge" axis="0 0 1"/>
      <geom name="chassis" type="cylinder" pos="0 0 0.17" size="{BASE_RADIUS_M} 0.15" mass="30" {link}
            rgba="0.9 0.9 0.92 1"/>
      <geom name="torso" type="box" pos="-0.08 0 0.67" size="0.1 0.14 0.35" mass="8" {link} rgba="0.85 0.85 0.88 1"/>
      <site name="lidar" pos="0 0 {SENSOR_HEIGHT_M}" size="0.03" rgba="0.1 0.1 0.1 1" group="{g}"/>
      <body name="head" pos="-0.02 0 1.12">
        <joint name="head_tilt" type="hinge" axis="0 1 0" range="-0.2 1.0" damping="0.5"/>
        <geom name="head" type="box" size="0.07 0.1 0.06" mass="1" {link} rgba="0.3 0.3 0.35 1"/>
        <camera name="head_cam" pos="0.08 0 0" xyaxes="0 -1 0 0 0 1" fovy="{CAMERA_FOVY_DEG}"/>
      </body>
      <body name="carriage" pos="0.05 0 0" gravcomp="1">
        <joint name="arm_lift" type="slide" axis="0 0 1" range="0.4 1.2" damping="20"/>
        <geom name="carriage" type="box" size="0.04 0.06 0.04" mass="1" {link} rgba="0.2 0.4 0.8 1"/>
        <body name="hand" pos="0.10 0 0" gravcomp="1">
          <joint name="arm_reach" type="slide" axis="1 0 0" range="0 0.6" damping="20"/>
          <geom name="arm_link" type="box" pos="-0.12 0 0" size="0.12 0.02 0.02" mass="0.5" {link}
                rgba="0.2 0.4 0.8 1"/>
          <geom name="palm" type="box" size="0.02 0.08 0.025" mass="0.3" {link} rgba="0.25 0.25 0.3 1"/>
          <body name="finger_left" gravcomp="1">
            <joint name="finger_left" type="slide" axis="0 1 0" range="0 0.07" damping="2"/>
            <geom name="pad_left" type="box" pos="0.06 0.008 0" size="0.04 0.008 0.02" mass="0.05" {pad}/>
          </body>
          <body name="finger_right" gravcomp="1">
            <joint name="finger_right" type="slide" axis="0 -1 0" range="0 0.07" damping="2"/>
            <geom name="pad_right" type="box" pos="0.06 -0.008 0" size="0.04 0.008 0.02" mass="0.05" {pad}/>
          </body>
        </body>
      </body>
    </body>"""


def robot_actuators_xml() -> str:
    grip = f'kp="300" dampratio="1" forcerange="-{GRIP_FORCE_N} {GRIP_FORCE_N}" ctrlrange="0 0.07"'
    return f"""<actuator>
    <velocity name="base_x" joint="base_x" kv="1000" forcerange="-1500 1500"/>
    <velocity name="base_y" joint="base_y" kv="1000" forcerange="-1500 1500"/>
    <velocity name="base_yaw" joint="base_yaw" kv="150" forcerange="-400 400"/>
    <position name="head_tilt" joint="head_tilt" kp="40" dampratio="1"/>
    <position name="arm_lift" joint="arm_lift" kp="3000" dampratio="1" forcerange="-300 300"/>
    <position name="arm_reach" joint="arm_reach" kp="1500" dampratio="1" forcerange="-150 150"/>
    <position name="finger_left" joint="finger_left" {grip}/>
    <position name="finger_right" joint="finger_right" {grip}/>
  </actuator>"""


class Robot:
    """Named access to the robot in a compiled model (indices looked up once)."""

    def __init__(self, mujoco, model, data) -> None:
        self.mj = mujoco
        self.model = model
        self.data = data
        joint = lambda name: model.joint(name)
        self.qpos = {n: int(joint(n).qposadr[0]) for n in _JOINTS}
        self.qvel = {n: int(joint(n).dofadr[0]) for n in _JOINTS}
        self.act = {n: int(model.actuator(n).id) for n in _ACTUATORS}
        self.base_body = int(model.body("base").id)
        self.lidar_site = int(model.site("lidar").id)
        self.camera = int(model.camera("head_cam").id)
        self.pads = (int(model.geom("pad_left").id), int(model.geom("pad_right").id))
        self.ray_groups = np.array([1, 0, 0, 0, 0, 0], dtype=np.uint8)
        self.view_groups = np.array([1, 0, 1, 0, 0, 0], dtype=np.uint8)
        """What can hide a cube from the camera: the world and other cubes, not the robot's own
        thin arm (image segmentation masks it out)."""

    # ----- state -----

    def pose(self) -> tuple[float, float, float]:
        q = self.data.qpos
        return float(q[self.qpos["base_x"]]), float(q[self.qpos["base_y"]]), float(q[self.qpos["base_yaw"]])

    def set_pose(self, x: float, y: float, yaw: float) -> None:
        q = self.data.qpos
        q[self.qpos["base_x"]], q[self.qpos["base_y"]], q[self.qpos["base_yaw"]] = x, y, yaw

    def joint(self, name: str) -> float:
        return float(self.data.qpos[self.qpos[name]])

    def arm(self) -> ArmPose:
        return ArmPose(self.joint("arm_lift"), self.joint("arm_reach"))

    # ----- commands -----

    def drive(self, forward: float, yaw_rate: float) -> None:
        """Differential drive: forward speed along the true heading, no sideways slip."""
        _, _, yaw = self.pose()
        ctrl = self.data.ctrl
        ctrl[self.act["base_x"]] = forward * math.cos(yaw)
        ctrl[self.act["base_y"]] = forward * math.sin(yaw)
        ctrl[self.act["base_yaw"]] = yaw_rate

    def stop_base(self) -> None:
        self.drive(0.0, 0.0)

    def set_arm(self, pose: ArmPose) -> None:
        self.data.ctrl[self.act["arm_lift"]] = pose.lift
        self.data.ctrl[self.act["arm_reach"]] = pose.reach

    def set_fingers(self, half_gap: float) -> None:
        self.data.ctrl[self.act["finger_left"]] = half_gap
        self.data.ctrl[self.act["finger_right"]] = half_gap

    def set_grip_force(self, newtons: float) -> None:
        for name in ("finger_left", "finger_right"):
            self.model.actuator_forcerange[self.act[name]] = (-newtons, newtons)

    def set_head(self, tilt: float) -> None:
        self.data.ctrl[self.act["head_tilt"]] = tilt

    def hold_still(self) -> None:
        """Targets equal to the present joint values, so nothing moves at start."""
        self.stop_base()
        self.set_arm(self.arm())
        self.set_head(self.joint("head_tilt"))
        self.set_fingers(self.joint("finger_left"))

    # ----- sensors -----

    def range_scan(self, angles: np.ndarray, max_range: float) -> np.ndarray:
        """Distances along ``angles`` (radians, robot frame) to the static world; ``max_range`` if none."""
        _, _, yaw = self.pose()
        origin = np.array(self.data.site_xpos[self.lidar_site], dtype=np.float64)
        headings = yaw + angles
        vec = np.zeros((len(angles), 3))
        vec[:, 0], vec[:, 1] = np.cos(headings), np.sin(headings)
        geom = np.zeros(len(angles), dtype=np.int32)
        dist = np.zeros(len(angles))
        self.mj.mj_multiRay(
            self.model,
            self.data,
            origin,
            vec.ravel(),
            self.ray_groups,
            1,
            self.base_body,
            geom,
            dist,
            None,
            len(angles),
            max_range,
        )
        dist[(geom < 0) | (dist < 0) | (dist > max_range)] = max_range
        return dist

    def sees(self, point: np.ndarray, geom_id: int, max_range: float = 2.5) -> bool:
        """Whether ``point`` (the centre of geom ``geom_id``) is inside the head camera's view, not hidden
        behind the world or another cube."""
        position = self.data.cam_xpos[self.camera]
        frame = self.data.cam_xmat[self.camera].reshape(3, 3)
        local = frame.T @ (point - position)
        depth = -local[2]
        if depth <= 0.05 or depth > max_range:
            return False
        half = math.tan(math.radians(CAMERA_FOVY_DEG) / 2)
        if abs(local[1]) > half * depth or abs(local[0]) > half * depth * 4 / 3:
            return False
        hit = np.zeros(1, dtype=np.int32)
        self.mj.mj_ray(self.model, self.data, position, point - position, self.view_groups, 1, -1, hit, None)
        return int(hit[0]) == geom_id


_JOINTS = ("base_x", "base_y", "base_yaw", "head_tilt", "arm_lift", "arm_reach", "finger_left", "finger_right")
_ACTUATORS = ("base_x", "base_y", "base_yaw", "head_tilt", "arm_lift", "arm_reach", "finger_left", "finger_right")
