"""One episode's physics: the model, the robot, its filter, faults and the clock.

Controllers are generators: they set actuator commands and ``yield`` to let one control
period of physics pass. :meth:`MujocoWorld.run` drives one for at most a tick's worth of
simulated time. The base only moves while a controller commands it in that period, so a
halted action leaves the robot standing.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable

import numpy as np

from evobt.rng import RandomStream
from evobt.sims.mujoco.clock import CONTROL_DT, PeriodClock
from evobt.sims.mujoco.faults import FaultInjector
from evobt.sims.mujoco.goal import CubesAtGoal
from evobt.sims.mujoco.lib import load_mujoco
from evobt.sims.mujoco.localisation import ParticleFilter, RangeMap
from evobt.sims.mujoco.robot import FINGER_OPEN_M, HEAD_DOWN_RAD, STRETCHED, TUCKED, Robot
from evobt.sims.mujoco.scene import GRASP_WELD, LAYOUT, build_mjcf, pose_yaw
from evobt.tasks.pickplace import world
from evobt.tasks.pickplace.faults import FaultLevel


class MujocoWorld(PeriodClock, CubesAtGoal):
    """State of one episode of one cube layout."""

    def __init__(self, cube_spawns: list[int], faults: FaultLevel, stream: RandomStream) -> None:
        self.mj = mj = load_mujoco()
        self.model = mj.MjModel.from_xml_string(build_mjcf(cube_spawns))
        self.data = mj.MjData(self.model)
        self.robot = Robot(mj, self.model, self.data)
        self.rng = np.random.default_rng(stream.next_u64())
        self.faults = FaultInjector(faults, stream)
        self.cubes = [int(self.model.body(f"cube{k}").id) for k in range(len(cube_spawns))]
        self.cube_geoms = [int(self.model.geom(f"cube{k}").id) for k in range(len(cube_spawns))]
        self._cube_index = {geom: cube for cube, geom in enumerate(self.cube_geoms)}
        self._welds = [int(self.model.equality(f"{GRASP_WELD}{k}").id) for k in range(len(cube_spawns))]
        self._hand = int(self.model.body("hand").id)
        sx, sy = world.POSES[world.SPAWN]
        self.robot.set_pose(sx, sy, pose_yaw(world.SPAWN))
        self.data.qpos[self.robot.qpos["arm_lift"]] = STRETCHED.lift
        self.data.qpos[self.robot.qpos["arm_reach"]] = STRETCHED.reach
        self.data.qpos[self.robot.qpos["head_tilt"]] = HEAD_DOWN_RAD
        mj.mj_forward(self.model, self.data)
        self.robot.hold_still()
        ex, ey = world.INITIAL_ESTIMATE
        self.filter = ParticleFilter(RangeMap(LAYOUT), self.rng, (ex, ey, pose_yaw(world.SPAWN)))
        self.manipulating = False
        self.moving = False
        self.grasped: int | None = None
        """The cube a pick lifted off its support; the hand holds it until the gripper opens."""
        self.arm_mode: str | None = "stretch"
        """The named configuration the arm last reached (the state machine's arm state)."""
        self.visited = [False, False, False]
        self.failures: Counter[str] = Counter()
        self.observer: Callable[[str], None] | None = None
        self._last_scan = 0.0
        self._step_physics(0.3)

    @property
    def time(self) -> float:
        return float(self.data.time)

    # ----- the clock -----

    def _step_physics(self, seconds: float) -> None:
        self.mj.mj_step(self.model, self.data, max(1, round(seconds / self.model.opt.timestep)))

    def advance(self) -> None:
        """One control period: physics, odometry into the filter, and a scan now and then."""
        before = self.robot.pose()
        self._step_physics(CONTROL_DT)
        self.robot.stop_base()
        self.odometry(before)

    # ----- physical facts the conditions read -----

    def cube_position(self, cube: int) -> np.ndarray:
        return np.array(self.data.xpos[self.cubes[cube]])

    def pinched_cube(self) -> int | None:
        """The cube both finger pads touch, if any."""
        left, right = self.robot.pads
        touching: dict[int, set[int]] = {}
        for first, second in self.data.contact.geom.tolist():
            for pad, other in ((first, second), (second, first)):
                if pad in (left, right) and other in self._cube_index:
                    touching.setdefault(self._cube_index[other], set()).add(pad)
        for cube, pads in touching.items():
            if len(pads) == 2:
                return cube
        return None

    def grasp(self, cube: int) -> None:
        """Hold ``cube`` where the pads have it, rigidly, until the gripper opens.

        Friction alone lets a pinched cube creep along the pads whenever the base turns
        (about 1.7 mm/s at a localisation sweep's 0.8 rad/s, whatever the grip force,
        friction coefficient, cone or solver iterations: an artefact of integrating soft
        contacts, not of the grip), so after three sweeps the cube falls out. A real grip
        of 6 N does not let a 0.1 kg cube go at 0.04 N of centripetal load; the weld holds
        it as that grip would."""
        mj, weld = self.mj, self._welds[cube]
        body = self.cubes[cube]
        hand_rotation = self.data.xmat[self._hand].reshape(3, 3)
        relative = hand_rotation.T @ (self.data.xpos[body] - self.data.xpos[self._hand])
        inverse, turn = np.zeros(4), np.zeros(4)
        mj.mju_negQuat(inverse, self.data.xquat[self._hand])
        mj.mju_mulQuat(turn, inverse, self.data.xquat[body])
        self.model.eq_data[weld, :3] = 0.0
        self.model.eq_data[weld, 3:6] = relative
        self.model.eq_data[weld, 6:10] = turn
        self.model.eq_data[weld, 10] = 1.0
        self.data.eq_active[weld] = 1
        self.grasped = cube

    def open_gripper(self) -> None:
        """Open the fingers; whatever the hand held is let go."""
        self.robot.set_fingers(FINGER_OPEN_M)
        self.data.eq_active[:] = 0

    def arm_tucked(self) -> bool:
        """Whether the arm stands in its tucked configuration (what a move asks of an empty hand)."""
        return self.robot.arm().near(TUCKED)

    def held_cube(self) -> int | None:
        """The grasped cube while the pads pinch it: a grasp is established by lifting, and
        held (:meth:`grasp`) until the gripper opens."""
        if self.grasped is None or self.pinched_cube() != self.grasped:
            return None
        return self.grasped
