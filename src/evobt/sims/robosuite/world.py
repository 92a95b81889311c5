"""One robosuite episode's state: the environment, Tiago, its filter, faults and the clock.

It offers what evobt's MuJoCo controllers and leaves read of a world (the filter, the
robot's pose, head and base, the held cube, the clock), so localisation, navigation and
the head are the same controllers in both simulators (:mod:`evobt.sims.mujoco.controllers`),
and the tree's leaves the same behaviors (:mod:`evobt.sims.mujoco.behaviors`). Only the
arm's skills are Tiago's own (:mod:`.skills`).

A control period is robosuite's (10 Hz, :data:`CONTROL_DT`, as evobt's MuJoCo world),
each one ``env.step`` of the shipped controllers at robosuite's own physics settings.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from evobt.rng import RandomStream
from evobt.sims.mujoco.clock import PeriodClock
from evobt.sims.mujoco.faults import FaultInjector
from evobt.sims.mujoco.goal import CubesAtGoal
from evobt.sims.mujoco.localisation import ParticleFilter, RangeMap
from evobt.sims.mujoco.robot import HEAD_DOWN_RAD
from evobt.sims.mujoco.scene import LAYOUT, pose_yaw
from evobt.sims.robosuite.arena import PaperMapEnv
from evobt.sims.robosuite.tiago import ARM_POSES, HAND_DOWN, Tiago
from evobt.tasks.pickplace import world as spec
from evobt.tasks.pickplace.faults import FaultLevel

SETTLE_PERIODS = 30


HEAD_SETTLED_RAD = 0.02
"""The head's tilt is read as where it last settled: within this of its target."""


class Body:
    """Tiago as evobt's MuJoCo controllers drive a robot: a base told (forward, turn) for the
    next period, a head whose tilt reads positive downward, and its pose.

    The head's tilt reads where the head last settled, not where it is on its way: Tiago's
    head takes over a second (a tick) to tilt down, and read mid-way, the ``up`` leaf
    before ``down`` in a sequence would find the head not up and start again, a loop the
    state machine (whose head turns at the end of its action) never has. The arm is read
    so too (the world's ``arm_mode``), in both simulators."""

    def __init__(self, tiago: Tiago) -> None:
        self.tiago = tiago
        self.base = (0.0, 0.0, 0.0)
        self.settled_tilt = -tiago.head[1]

    def pose(self) -> tuple[float, float, float]:
        return self.tiago.pose()

    def drive(self, forward: float, yaw_rate: float) -> None:
        self.base = (forward, 0.0, yaw_rate)

    def shift(self, forward: float, left: float) -> None:
        """A holonomic step, which Tiago's base can make (a pick lines the hand up with it)."""
        self.base = (forward, left, 0.0)

    def joint(self, name: str) -> float:
        if name != "head_tilt":
            raise KeyError(name)
        target = -self.tiago.head[1]
        if abs(-self.tiago.head_tilt() - target) < HEAD_SETTLED_RAD:
            self.settled_tilt = target
        return self.settled_tilt

    def set_head(self, tilt: float) -> None:
        self.tiago.head[1] = -tilt

    def sees(self, point: np.ndarray, geoms: set[int]) -> bool:
        return self.tiago.sees(point, geoms)

    def range_scan(self, angles: np.ndarray, max_range: float) -> np.ndarray:
        return self.tiago.range_scan(angles, max_range)


class RobosuiteWorld(PeriodClock, CubesAtGoal):
    """State of one episode of one cube layout, in an environment reset for it."""

    def __init__(self, env: PaperMapEnv, faults: FaultLevel, stream: RandomStream) -> None:
        self.env = env
        env.reset()
        self.tiago = Tiago(env)
        self.robot = Body(self.tiago)
        self.rng = np.random.default_rng(stream.next_u64())
        self.faults = FaultInjector(faults, stream)
        self.cubes = list(range(len(env.cubes)))
        self.cube_geoms = env.cube_geoms
        """Each cube's collision shapes (what the head camera's ray must meet first)."""
        self.manipulating = False
        self.moving = False
        self.grasped: int | None = None
        self.arm_mode: str | None = "stretch"
        self.visited = [False, False, False]
        self.failures: Counter[str] = Counter()
        self.observer: Callable[[str], None] | None = None
        self._start = float(env.sim.data.time)
        self._last_scan = 0.0
        self.home_rotation = self.tiago.hand_rotation_local()
        """The hand's turn in the base's frame in Tiago's home pose (the tucked arm's)."""
        self._settle("stretch", HEAD_DOWN_RAD)
        self._start = float(env.sim.data.time)
        ex, ey = spec.INITIAL_ESTIMATE
        self.filter = ParticleFilter(RangeMap(LAYOUT), self.rng, (ex, ey, pose_yaw(spec.SPAWN)))

    def _settle(self, arm: str, head_tilt: float) -> None:
        """Before the clock starts: the hand to a named pose and the head to a tilt, as the
        spec's episode begins (arm stretched, head down)."""
        self.tiago.hand_goal = (np.array(ARM_POSES[arm]), self.hand_rotation(arm))
        self.robot.set_head(head_tilt)
        for _ in range(SETTLE_PERIODS):
            self.tiago.step()

    def hand_rotation(self, arm: str) -> np.ndarray:
        """The hand's turn in a named arm pose: down, but as it starts in the tucked (home) pose."""
        return self.home_rotation if arm == "tuck" else HAND_DOWN

    # ----- what MuJoCo's filmstrip renders from -----

    @property
    def mj(self) -> Any:
        import mujoco

        return mujoco

    @property
    def model(self) -> Any:
        return self.env.sim.model._model

    @property
    def data(self) -> Any:
        return self.env.sim.data._data

    @property
    def time(self) -> float:
        return float(self.env.sim.data.time) - self._start

    # ----- the clock -----

    def advance(self) -> None:
        """One control period: the commands, odometry into the filter, a scan now and then."""
        before = self.robot.pose()
        self.tiago.step(base=self.robot.base)
        self.robot.base = (0.0, 0.0, 0.0)
        self.odometry(before, sideways=True)

    # ----- physical facts the conditions read -----

    def cube_position(self, cube: int) -> np.ndarray:
        return np.array(self.env.sim.data.body_xpos[self.env.cube_bodies[cube]])

    def grasping(self, cube: int) -> bool:
        """robosuite's own grasp check: both finger pads touch the cube."""
        return bool(self.env._check_grasp(gripper=self.env.robots[0].gripper["right"],
                                          object_geoms=self.env.cubes[cube]))

    def pinched_cube(self) -> int | None:
        return next((cube for cube in self.cubes if self.grasping(cube)), None)

    def open_gripper(self) -> None:
        self.tiago.grip = -1.0

    def held_cube(self) -> int | None:
        """The cube a pick lifted, while the pads still hold it."""
        if self.grasped is None or not self.grasping(self.grasped):
            return None
        return self.grasped

    def arm_tucked(self) -> bool:
        return self.arm_mode == "tuck"

    def head_down(self) -> bool:
        return abs(self.robot.joint("head_tilt") - HEAD_DOWN_RAD) < 0.1
