"""MuJoCo episodes as a fitted model reads them: the abstract state of
:mod:`evobt.tasks.pickplace.abstract`, read from the physics."""

from __future__ import annotations

from evobt.engine.leaves import Condition
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.sims.mujoco import controllers
from evobt.sims.mujoco.behaviors import HEAD_TOLERANCE, _condition
from evobt.sims.mujoco.episode import play_mujoco
from evobt.sims.mujoco.fitness import episode_cost
from evobt.sims.mujoco.robot import HEAD_DOWN_RAD, HEAD_UP_RAD
from evobt.sims.mujoco.scene import pose_yaw
from evobt.sims.mujoco.world import MujocoWorld
from evobt.tasks.fitted.record import EpisodeLog, Observation, Observe, PartLog, RecordingLeaf
from evobt.tasks.pickplace import world as layout
from evobt.tasks.pickplace.abstract import WEIGHTS
from evobt.tasks.pickplace.behaviors import CONDITIONS
from evobt.tasks.pickplace.faults import FaultLevel
from evobt.tasks.pickplace.simulator import ARM_DOWN, ARM_PICK, ARM_PLACE, ARM_STRETCHED, ARM_TUCKED, ARM_UP

ARM_CODES = {"stretch": ARM_STRETCHED, "tuck": ARM_TUCKED, "all_up": ARM_UP, "all_down": ARM_DOWN,
             "pick": ARM_PICK, "place": ARM_PLACE}
"""The arm's named configurations as the state machine numbers them."""
HEAD_BETWEEN = 2


def mujoco_observer(w: MujocoWorld, delta: float) -> Observe:
    checks = [_condition(token, w) for token in CONDITIONS]
    poses = [(layout.POSES[p], pose_yaw(p)) for p in range(len(layout.POSES))]

    def place() -> int:
        return next((p for p, (target, yaw) in enumerate(poses) if controllers.near_pose(w, target, yaw)), -1)

    def head() -> int:
        tilt = w.robot.joint("head_tilt")
        if abs(tilt - HEAD_UP_RAD) <= HEAD_TOLERANCE:
            return 1
        return 0 if abs(tilt - HEAD_DOWN_RAD) <= HEAD_TOLERANCE else HEAD_BETWEEN

    def observe() -> Observation:
        held = w.held_cube()
        arm = -1 if w.arm_mode is None else ARM_CODES[w.arm_mode]
        state = (*(int(check()) for check in checks), place(), head(), arm, -1 if held is None else held,
                 int(w.manipulating), int(w.moving))
        cost = episode_cost(w, 0, delta) - WEIGHTS.time * w.time
        return Observation(state, cost, w.task_done(), w.time)

    return observe


def record_mujoco(tree: Tree, layouts: list[list[int]], faults: FaultLevel, delta: float,
                  stream: RandomStream) -> EpisodeLog:
    """A MuJoCo episode (each layout in turn, as scored) recorded step by step."""
    parts: list[PartLog] = []
    fitness = 0.0
    completed = True
    length = tree_length(tree)
    for cubes in layouts:
        watch: dict[str, object] = {}

        def on_start(w: MujocoWorld, label: str, watch: dict[str, object] = watch) -> None:
            if label == "start":
                watch["observe"] = observe = mujoco_observer(w, delta)
                watch["part"] = PartLog(observe())

        def wrap(behavior: Behavior, watch: dict[str, object] = watch) -> Behavior:
            if isinstance(behavior, Condition):
                return behavior
            return RecordingLeaf(behavior.token, behavior, watch["observe"], watch["part"])  # type: ignore[attr-defined, arg-type]

        w, _ = play_mujoco(tree, cubes, faults, stream, observer=on_start, wrap_leaf=wrap)
        part: PartLog = watch["part"]  # type: ignore[assignment]
        part.end = watch["observe"]()  # type: ignore[operator]
        parts.append(part)
        fitness -= episode_cost(w, length, delta) / len(layouts)
        completed = completed and w.task_done()
    return EpisodeLog(parts, fitness, completed)
