"""The paper's map as a robosuite environment: robosuite's arena, tables, boxes and Tiago.

Runs in robosuite's own interpreter (see :mod:`evobt.sims.robosuite.link`). Every piece
is robosuite's: the floor and tables are a ``MultiTableArena``, the room's walls, the
obstacles and the cubes are ``BoxObject`` models (walls and obstacles without a joint, so
fixed), the robot is its ``Tiago`` with the ``BASIC`` composite controller it ships with
(operational-space arms, joint-position torso and head, joint-velocity base). Tables,
obstacles and walls stand where evobt's MuJoCo scene puts them
(:data:`evobt.sims.mujoco.scene.LAYOUT`, from the spec's poses), so the particle filter's
map and the path planner are the same for both simulators.

The few known faults of the shipped robot are mended in :mod:`.patches`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from evobt.sims.mujoco.scene import CUBE_HALF_M, LAYOUT, TABLE_TOP_M, TABLES, Box, pose_yaw
from evobt.sims.robosuite.load import import_robosuite
from evobt.sims.robosuite.patches import mend_tiago
from evobt.sims.robosuite.tiago import STATIC_RAY_GROUP
from evobt.tasks.pickplace import world as spec

rs = import_robosuite()

from robosuite.environments.manipulation.manipulation_env import ManipulationEnv  # noqa: E402
from robosuite.models.arenas import MultiTableArena  # noqa: E402
from robosuite.models.objects import BoxObject  # noqa: E402
from robosuite.models.tasks import ManipulationTask  # noqa: E402

TABLE_THICKNESS_M = 0.05
CUBE_DENSITY = 800.0
"""0.1 kg for a 5 cm cube, as in evobt's MuJoCo scene."""
CONTROL_FREQ = 10
CUBE_COLOURS = ((0.85, 0.15, 0.15, 1.0), (0.15, 0.6, 0.2, 1.0), (0.15, 0.3, 0.85, 1.0))
STATIC_COLOUR = (0.72, 0.72, 0.7, 1.0)


def _static_box(box: Box) -> Any:
    half = box.height / 2
    obj = BoxObject(name=box.name, size=[box.half_x, box.half_y, half], rgba=STATIC_COLOUR, joints=None)
    obj.get_obj().set("pos", f"{box.x} {box.y} {half}")
    return obj


class PaperMapEnv(ManipulationEnv):
    """Tiago in the paper's room, with one cube per spawn of a layout (spec section 3);
    ``mend=False`` leaves the shipped robot's faults in (to measure them)."""

    def __init__(self, cube_spawns: Sequence[int], mend: bool = True, **kwargs: Any) -> None:
        self.cube_spawns = list(cube_spawns)
        self.mend = mend
        for key, value in (("has_renderer", False), ("has_offscreen_renderer", False), ("use_camera_obs", False),
                           ("ignore_done", True), ("initialization_noise", None), ("hard_reset", False),
                           ("control_freq", CONTROL_FREQ)):
            kwargs.setdefault(key, value)
        super().__init__(robots="Tiago", **kwargs)

    def _load_model(self) -> None:
        super()._load_model()
        robot = self.robots[0].robot_model
        sx, sy = spec.POSES[spec.SPAWN]
        robot.set_base_xpos([sx, sy, 0.0])
        robot.set_base_ori([0.0, 0.0, pose_yaw(spec.SPAWN)])
        tables = [(box.x, box.y, TABLE_TOP_M) for box in TABLES]
        sizes = [(2 * box.half_x, 2 * box.half_y, TABLE_THICKNESS_M) for box in TABLES]
        arena = MultiTableArena(table_offsets=tables, table_full_sizes=sizes, has_legs=True)
        arena.set_origin([0, 0, 0])
        arena.set_camera("overview", [0.0, -22.0, 17.0], _look_down_quat())
        self.statics = [_static_box(box) for box in LAYOUT if box not in TABLES]
        self.cubes = [BoxObject(name=f"cube{k}", size=[CUBE_HALF_M] * 3, rgba=CUBE_COLOURS[k], density=CUBE_DENSITY)
                      for k in range(len(self.cube_spawns))]
        self.model = ManipulationTask(mujoco_arena=arena, mujoco_robots=[robot],
                                      mujoco_objects=[*self.statics, *self.cubes])

    def _setup_references(self) -> None:
        super()._setup_references()
        model = self.sim.model
        if self.mend:
            mend_tiago(model, self.robots[0])
        self.cube_bodies = [model.body_name2id(cube.root_body) for cube in self.cubes]
        self.cube_geoms = [{model.geom_name2id(name) for name in cube.contact_geoms} for cube in self.cubes]
        fixed = [name for box in self.statics for name in box.contact_geoms]
        fixed += [f"table{k}_collision" for k in range(len(TABLES))]
        for name in fixed:  # the range scan's targets: the room's fixed shapes (only rays read groups)
            model.geom_group[model.geom_name2id(name)] = STATIC_RAY_GROUP

    def _reset_internal(self) -> None:
        super()._reset_internal()
        for cube, spawn in zip(self.cubes, self.cube_spawns, strict=True):
            x, y, _ = spec.CUBE_SPAWNS[spawn]
            position = [x, y, TABLE_TOP_M + CUBE_HALF_M + 0.001]
            self.sim.data.set_joint_qpos(cube.joints[0], np.array([*position, 1.0, 0.0, 0.0, 0.0]))

    def reward(self, action: Any = None) -> float:
        return 0.0

    def _check_success(self) -> bool:
        return False


def _look_down_quat() -> list[float]:
    """A camera looking along +y and 38 degrees down (wxyz), for the overview of the room."""
    tilt = math.radians(52.0)
    return [math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0]
