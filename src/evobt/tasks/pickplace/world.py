"""The fixed geometry of the paper's world (spec section 3), as data.

Robot poses are (x, y) in metres and are referred to by index; a robot stopped between
two poses stands at :data:`ELSEWHERE`. Cube poses are (x, y, z).
"""

from __future__ import annotations

SPAWN = 0
PICK_TABLE_0 = 1
PICK_TABLE_1 = 2
PICK_TABLE_2 = 3
PLACE_TABLE = 4
ELSEWHERE = -1

POSE_NAMES = (
    "spawn",
    "pick_table0",
    "pick_table1",
    "pick_table2",
    "place_table",
    *(f"random{k}" for k in range(1, 10)),
    "origin",
)

POSES: tuple[tuple[float, float], ...] = (
    (2.40, -11.0),
    (-1.148, -6.1),
    (-2.32, -10.52),
    (-0.54, -0.545),
    (2.6009, -1.7615),
    (-2.0, -9.0),
    (-4.0, -9.0),
    (2.0, 7.0),
    (-4.0, 0.0),
    (-3.0, -5.0),
    (3.0, -10.0),
    (-4.0, -12.0),
    (-3.0, -2.0),
    (4.0, 1.0),
    (0.0, 0.0),
)
ORIGIN = len(POSES) - 1
PICK_TABLES = (PICK_TABLE_0, PICK_TABLE_1, PICK_TABLE_2)
PICK_OR_PLACE_TABLES = (*PICK_TABLES, PLACE_TABLE)


def random_pose(k: int) -> int:
    """Index of distractor pose ``k`` (1 to 9)."""
    return PLACE_TABLE + k


INITIAL_ESTIMATE = (-0.03343, -0.0321)
CUBE_SPAWNS: tuple[tuple[float, float, float], ...] = (
    (-1.13053, -6.65365, 0.8625),
    (-2.32, -11.07, 0.865),
    (-1.086, -0.545, 0.866),
)
CUBE_GOAL = (3.1509, -1.7615, 0.8625)

VELOCITY = 0.3
SAFE_DETOUR_M = 15.0
PICK_REACH_M = 0.8
HELD_CUBE_OFFSET_M = 0.3


def heading(pose: int) -> tuple[int, int]:
    """The direction the robot faces at a pose; a held cube sits 0.3 m that way."""
    if pose == SPAWN:
        return (0, 1)
    if pose in (PICK_TABLE_0, PICK_TABLE_1):
        return (0, -1)
    if pose == PICK_TABLE_2:
        return (-1, 0)
    return (1, 0)
