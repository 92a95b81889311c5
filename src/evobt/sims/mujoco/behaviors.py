"""The tree's leaves in MuJoCo: the same tokens as :mod:`evobt.tasks.pickplace.behaviors`.

Conditions read the physics (contacts, cube poses, joint values) and the filter's own
verdict on whether it is localised. Actions keep the state machine's memory and reset
rules, so a tree ticks the same way in both simulators; the difference is what happens
once an action runs: instead of one instant transition, a controller acts over as many
ticks as it needs (each tick lets up to :data:`TICK_S` of physics pass) and its result
comes from the physics.
"""

from __future__ import annotations

from collections.abc import Callable
from types import ModuleType

from evobt.engine.leaves import Condition
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.sims.mujoco import controllers as c
from evobt.sims.mujoco.clock import Controller
from evobt.sims.mujoco.robot import ALL_DOWN, ALL_UP, HEAD_DOWN_RAD, HEAD_UP_RAD, STRETCHED, TUCKED
from evobt.sims.mujoco.scene import pose_yaw
from evobt.sims.mujoco.world import MujocoWorld
from evobt.tasks.pickplace import world as layout
from evobt.tasks.pickplace.behaviors import (
    ARM_ACTIONS,
    FLAG_MANIPULATING,
    FLAG_MOVING,
    FLAG_NONE,
    MOVE_ACTIONS,
    VOCABULARY,
    set_action_flag,
)
from evobt.tasks.pickplace.simulator import ARM_DOWN, ARM_STRETCHED, ARM_TUCKED, ARM_UP

TICK_S = 1.0
HEAD_TOLERANCE = 0.05
VISIT_RADIUS_M = 0.5
ARM_POSES = {
    ARM_TUCKED: ("tuck", TUCKED),
    ARM_STRETCHED: ("stretch", STRETCHED),
    ARM_UP: ("all_up", ALL_UP),
    ARM_DOWN: ("all_down", ALL_DOWN),
}


class ControlledAction:
    """The state machine's action memory around a physical controller.

    Empty memory: start (RUNNING, raise the flag) without acting. RUNNING: run the
    controller for one tick; when it finishes remember its result and lower the flag.
    Otherwise repeat the result until the reset rule empties the memory.
    """

    __slots__ = ("controller", "flag", "make", "memory", "reset_rule", "token", "world")

    def __init__(
        self,
        world: MujocoWorld,
        token: str,
        reset_rule: Callable[[], bool],
        make: Callable[[], Controller],
        flag: int = FLAG_NONE,
    ) -> None:
        self.world = world
        self.token = token
        self.reset_rule = reset_rule
        self.make = make
        self.flag = flag
        self.memory: Status | None = None
        self.controller: Controller | None = None

    def initialise(self) -> None:
        if self.reset_rule():
            self.memory = None

    def update(self) -> Status:
        if self.memory is None:
            self.memory = Status.RUNNING
            self.controller = None
            self._set_flag(True)
        elif self.memory == Status.RUNNING:
            if self.controller is None:
                self.controller = self.make()
            result = self.world.run(self.controller, TICK_S)
            if result is not None:
                self.controller = None
                self._set_flag(False)
                self.memory = Status.SUCCESS if result else Status.FAILURE
                if not result:
                    self.world.failures[self.token] += 1
                self.world.notify(f"{self.token}: {'ok' if result else 'failed'}")
        return self.memory

    def _set_flag(self, value: bool) -> None:
        set_action_flag(self.world, self.flag, value)


def _condition(token: str, w: MujocoWorld) -> Callable[[], bool]:
    if token == "have_block?":
        return lambda: w.held_cube() is not None
    if token == "not_have_block?":
        return lambda: w.held_cube() is None
    if token == "localised?":
        return lambda: w.filter.converged
    if token == "tucked?":
        return lambda: w.arm_mode == "tuck"
    if token == "task_done?":
        return w.task_done
    if token.startswith("cube") and token.endswith("_placed?"):
        cube = int(token[4])
        return lambda: w.cube_at_goal(cube) and w.held_cube() is None
    if token.startswith("table") and token.endswith("_visited?"):
        table = int(token[5])
        return lambda: w.visited[table]
    raise KeyError(token)


def _head(w: MujocoWorld) -> float:
    return w.robot.joint("head_tilt")


def _pick(w: MujocoWorld, skills: ModuleType) -> Controller:
    """A pick attempt; afterwards, as in the state machine, the table the robot stands at is visited."""
    result = yield from skills.pick(w, w.faults.pick())
    x, y, _ = w.robot.pose()
    for index, pose in enumerate(layout.PICK_TABLES):
        px, py = layout.POSES[pose]
        if (px - x) ** 2 + (py - y) ** 2 < VISIT_RADIUS_M**2:
            w.visited[index] = True
    return result


def _move(w: MujocoWorld, token: str, skills: ModuleType) -> ControlledAction:
    pose, safe = MOVE_ACTIONS[token]
    target = layout.POSES[pose]
    yaw = pose_yaw(pose)

    def make() -> Controller:
        return skills.navigate(w, target, yaw, w.faults.move(w.held_cube() is not None, safe))

    return ControlledAction(w, token, lambda: not skills.near_pose(w, target, yaw), make, FLAG_MOVING)


def make_behavior(token: str, w: MujocoWorld, skills: ModuleType = c) -> Behavior:
    """A fresh behavior for one leaf token, bound to the episode's world ``w``.

    ``skills`` is the simulator's module of controllers (``localise``, ``head_to``,
    ``arm_to``, ``pick``, ``place``, ``navigate``, ``near_pose``): MuJoCo's by default,
    robosuite's (:mod:`evobt.sims.robosuite.skills`) for the same leaves on its Tiago."""
    if not VOCABULARY.knows(token):
        raise KeyError(token)
    if token.endswith("?"):
        return Condition(_condition(token, w))
    if token == "localise":
        return ControlledAction(
            w, token, lambda: not w.filter.converged, lambda: skills.localise(w, w.faults.localise())
        )
    if token == "up":
        return ControlledAction(
            w,
            token,
            lambda: not w.manipulating and abs(_head(w) - HEAD_UP_RAD) > HEAD_TOLERANCE,
            lambda: skills.head_to(w, HEAD_UP_RAD),
        )
    if token == "down":
        return ControlledAction(
            w,
            token,
            lambda: not w.moving and abs(_head(w) - HEAD_DOWN_RAD) > HEAD_TOLERANCE,
            lambda: skills.head_to(w, HEAD_DOWN_RAD),
        )
    if token in ARM_ACTIONS:
        name, pose = ARM_POSES[ARM_ACTIONS[token]]
        return ControlledAction(
            w, token, lambda: w.arm_mode != name, lambda: skills.arm_to(w, pose, name), FLAG_MANIPULATING
        )
    if token == "pick":
        return ControlledAction(w, token, lambda: w.held_cube() is None, lambda: _pick(w, skills), FLAG_MANIPULATING)
    if token == "place":
        return ControlledAction(
            w, token, lambda: w.held_cube() is not None, lambda: skills.place(w, w.faults.place()), FLAG_MANIPULATING
        )
    return _move(w, token, skills)
