"""The reference world as an MJCF string: room, tables, obstacles and cubes.

Everything is an axis-aligned box, so the same :data:`LAYOUT` serves MuJoCo (physics,
range rays, camera) and the particle filter's map. Robot poses, cube spawns and the goal
are the spec's (:mod:`evobt.tasks.pickplace.world`); each table sits in front of its
robot pose, in the direction the robot faces there, with the cube 8 cm in from its edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from evobt.sims.mujoco.robot import robot_actuators_xml, robot_body_xml
from evobt.tasks.pickplace import world

CUBE_HALF_M = 0.025
TABLE_TOP_M = 0.8375
TABLE_NEAR_EDGE_M = 0.47
TABLE_HALF_DEPTH_M = 0.25
TABLE_HALF_WIDTH_M = 0.4
ROOM_X = (-5.5, 5.5)
ROOM_Y = (-13.5, 8.5)
WALL_HALF_M = 0.05
WALL_HEIGHT_M = 1.2
STATIC_GROUP = 0
CUBE_GROUP = 2
CUBE_MASS_KG = 0.1
GRASP_WELD = "grasp"
"""Name prefix of the welds that hold a grasped cube to the hand (one per cube, all off at start)."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned box standing on the floor."""

    name: str
    x: float
    y: float
    half_x: float
    half_y: float
    height: float
    rgba: str


def pose_yaw(pose: int) -> float:
    """The heading the robot takes at a pose (the state machine's ``heading``)."""
    ax, ay = world.heading(pose)
    return math.atan2(ay, ax)


def _table(name: str, pose: int, rgba: str) -> Box:
    px, py = world.POSES[pose]
    ax, ay = world.heading(pose)
    centre = TABLE_NEAR_EDGE_M + TABLE_HALF_DEPTH_M
    half_x, half_y = (TABLE_HALF_DEPTH_M, TABLE_HALF_WIDTH_M) if ax else (TABLE_HALF_WIDTH_M, TABLE_HALF_DEPTH_M)
    return Box(name, px + centre * ax, py + centre * ay, half_x, half_y, TABLE_TOP_M, rgba)


def _walls() -> list[Box]:
    (x0, x1), (y0, y1) = ROOM_X, ROOM_Y
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    hx, hy = (x1 - x0) / 2 + WALL_HALF_M, (y1 - y0) / 2 + WALL_HALF_M
    grey = "0.75 0.75 0.72 1"
    return [
        Box("wall_south", cx, y0, hx, WALL_HALF_M, WALL_HEIGHT_M, grey),
        Box("wall_north", cx, y1, hx, WALL_HALF_M, WALL_HEIGHT_M, grey),
        Box("wall_west", x0, cy, WALL_HALF_M, hy, WALL_HEIGHT_M, grey),
        Box("wall_east", x1, cy, WALL_HALF_M, hy, WALL_HEIGHT_M, grey),
        Box("wall_mid", -3.75, -4.0, 1.75, WALL_HALF_M, WALL_HEIGHT_M, grey),
    ]


TABLES = (
    _table("pick_table0", world.PICK_TABLE_0, "0.55 0.4 0.25 1"),
    _table("pick_table1", world.PICK_TABLE_1, "0.55 0.4 0.25 1"),
    _table("pick_table2", world.PICK_TABLE_2, "0.55 0.4 0.25 1"),
    _table("place_table", world.PLACE_TABLE, "0.3 0.45 0.3 1"),
)
_OBSTACLE = "0.35 0.4 0.55 1"
OBSTACLES = (
    Box("crate_a", 1.2, -8.2, 0.4, 0.3, 1.0, _OBSTACLE),
    Box("crate_b", -4.2, -7.0, 0.5, 0.3, 1.0, _OBSTACLE),
    Box("shelf", 4.8, -5.0, 0.4, 1.2, 1.2, _OBSTACLE),
    Box("pillar", 0.8, -4.0, 0.25, 0.25, 1.2, _OBSTACLE),
    Box("cabinet", -4.8, -2.8, 0.4, 0.6, 1.2, _OBSTACLE),
    Box("bench", 1.8, 4.2, 0.8, 0.3, 0.9, _OBSTACLE),
    Box("pillar_b", -2.0, 5.5, 0.3, 0.3, 1.2, _OBSTACLE),
)
LAYOUT: tuple[Box, ...] = (*_walls(), *TABLES, *OBSTACLES)


def _box_geom(box: Box) -> str:
    h = box.height / 2
    return (
        f'<geom name="{box.name}" type="box" pos="{box.x} {box.y} {h}" size="{box.half_x} {box.half_y} {h}" '
        f'rgba="{box.rgba}" group="{STATIC_GROUP}"/>'
    )


def _cube_body(index: int, spawn: tuple[float, float, float]) -> str:
    colours = ("0.85 0.15 0.15 1", "0.15 0.6 0.2 1", "0.15 0.3 0.85 1")
    x, y, _ = spawn
    z = TABLE_TOP_M + CUBE_HALF_M + 0.001
    s = CUBE_HALF_M
    return (
        f'<body name="cube{index}" pos="{x} {y} {z}"><freejoint name="cube{index}"/>'
        f'<geom name="cube{index}" type="box" size="{s} {s} {s}" mass="{CUBE_MASS_KG}" rgba="{colours[index]}" '
        f'group="{CUBE_GROUP}" contype="1" conaffinity="7" condim="4" friction="1 0.02 0.001"/></body>'
    )


def build_mjcf(cube_spawns: list[int]) -> str:
    """The whole model: world, the robot at the spawn pose, and one cube per spawn index."""
    gx, gy, _ = world.CUBE_GOAL
    statics = "\n    ".join(_box_geom(box) for box in LAYOUT)
    cubes = "\n    ".join(_cube_body(k, world.CUBE_SPAWNS[spawn]) for k, spawn in enumerate(cube_spawns))
    welds = "\n    ".join(
        f'<weld name="{GRASP_WELD}{k}" body1="hand" body2="cube{k}" active="false"/>' for k in range(len(cube_spawns))
    )
    cx, cy = (ROOM_X[0] + ROOM_X[1]) / 2, (ROOM_Y[0] + ROOM_Y[1]) / 2
    fx, fy = (ROOM_X[1] - ROOM_X[0]) / 2 + 0.5, (ROOM_Y[1] - ROOM_Y[0]) / 2 + 0.5
    return f"""<mujoco model="evobt_pickplace">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" integrator="implicitfast" cone="pyramidal" noslip_iterations="3">
    <flag sleep="enable"/>
  </option>
  <visual><global offwidth="640" offheight="480"/><quality shadowsize="1024"/></visual>
  <default><geom contype="1" conaffinity="1" friction="1 0.02 0.001"/></default>
  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.8" rgb2="0.74 0.74 0.72" width="64" height="64"/>
    <material name="floor" texture="grid" texrepeat="22 22"/>
  </asset>
  <worldbody>
    <light pos="0 -2.5 12" dir="0 0 -1" directional="true" diffuse="0.7 0.7 0.7" castshadow="false"/>
    <light pos="0 -12 6" dir="0 0.6 -1" diffuse="0.35 0.35 0.35" castshadow="false"/>
    <geom name="floor" type="plane" pos="{cx} {cy} 0" size="{fx} {fy} 0.1" material="floor" group="{STATIC_GROUP}"
          contype="4" conaffinity="4"/>
    {statics}
    <geom name="goal_mark" type="cylinder" pos="{gx} {gy} {TABLE_TOP_M + 0.0005}" size="0.05 0.0005"
          rgba="1 0.85 0 1" contype="0" conaffinity="0" group="{CUBE_GROUP}"/>
    <camera name="overview" pos="0 -22 17" xyaxes="1 0 0 0 0.62 0.78" fovy="45"/>
    {cubes}
    {robot_body_xml()}
  </worldbody>
  <equality>
    {welds}
  </equality>
  {robot_actuators_xml()}
</mujoco>
"""
