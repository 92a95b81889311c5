"""The leaves of the pick-and-place vocabulary, bound to a :class:`PickPlaceWorld`.

Conditions read the state afresh at every tick. Actions are the reference's two-tick
actions: each instance has a memory that starts empty; ticked while not RUNNING it first
empties the memory if its *reset rule* holds; with an empty memory it starts (RUNNING,
raising the world's ``manipulating`` or ``moving`` flag for arm, pick, place and move
actions), when RUNNING it performs its transition and remembers the result, and
otherwise it repeats the remembered result without acting.
"""

from __future__ import annotations

from collections.abc import Callable

from evobt.engine.leaves import Condition
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.genome.tokens import Vocabulary
from evobt.tasks.pickplace import world
from evobt.tasks.pickplace.simulator import (
    ARM_DOWN,
    ARM_STRETCHED,
    ARM_TUCKED,
    ARM_UP,
    HEAD_DOWN,
    HEAD_UP,
    NO_CUBE,
    PickPlaceWorld,
)

FLAG_NONE, FLAG_MANIPULATING, FLAG_MOVING = 0, 1, 2


class TwoTickAction:
    """Start on one tick, act on the next, then repeat the result until reset."""

    __slots__ = ("flag", "memory", "perform", "reset_rule", "world")

    def __init__(
        self,
        world_: PickPlaceWorld,
        reset_rule: Callable[[], bool],
        perform: Callable[[], bool],
        flag: int = FLAG_NONE,
    ) -> None:
        self.world = world_
        self.reset_rule = reset_rule
        self.perform = perform
        self.flag = flag
        self.memory: Status | None = None

    def initialise(self) -> None:
        if self.reset_rule():
            self.memory = None

    def update(self) -> Status:
        if self.memory is None:
            self.memory = Status.RUNNING
            self._set_flag(True)
        elif self.memory == Status.RUNNING:
            self._set_flag(False)
            self.memory = Status.SUCCESS if self.perform() else Status.FAILURE
        return self.memory

    def _set_flag(self, value: bool) -> None:
        set_action_flag(self.world, self.flag, value)


def set_action_flag(world: object, flag: int, value: bool) -> None:
    """Raise or lower the world's ``manipulating`` or ``moving`` flag (any simulator with them)."""
    if flag == FLAG_MANIPULATING:
        world.manipulating = value  # type: ignore[attr-defined]
    elif flag == FLAG_MOVING:
        world.moving = value  # type: ignore[attr-defined]


ARM_ACTIONS = {"tuck": ARM_TUCKED, "stretch": ARM_STRETCHED, "all_up": ARM_UP, "all_down": ARM_DOWN}
MOVE_ACTIONS: dict[str, tuple[int, bool]] = {
    "move_pick0": (world.PICK_TABLE_0, False),
    "move_pick1": (world.PICK_TABLE_1, False),
    "move_pick2": (world.PICK_TABLE_2, False),
    "move_place": (world.PLACE_TABLE, False),
    "move_pick_s": (world.PICK_TABLE_0, True),
    "move_place_s": (world.PLACE_TABLE, True),
    **{f"move_rand_{k}": (world.random_pose(k), False) for k in range(1, 10)},
    "move_spawn": (world.SPAWN, False),
    "move_origin": (world.ORIGIN, False),
}
CONDITIONS = (
    "have_block?",
    "not_have_block?",
    "localised?",
    "tucked?",
    "cube0_placed?",
    "cube1_placed?",
    "cube2_placed?",
    "task_done?",
    "table0_visited?",
    "table1_visited?",
    "table2_visited?",
)
ACTIONS = ("localise", "up", "down", *ARM_ACTIONS, "pick", "place", *MOVE_ACTIONS)
VOCABULARY = Vocabulary(CONDITIONS, ACTIONS)


def _condition_check(token: str, w: PickPlaceWorld) -> Callable[[], bool]:
    if token == "have_block?":
        return lambda: w.held != NO_CUBE
    if token == "not_have_block?":
        return lambda: w.held == NO_CUBE
    if token == "localised?":
        return lambda: w.localised
    if token == "tucked?":
        return lambda: w.arm == ARM_TUCKED
    if token == "task_done?":
        return w.task_done
    if token.startswith("cube") and token.endswith("_placed?"):
        cube = int(token[4])
        return lambda: w.cube_at_goal(cube) and w.held == NO_CUBE
    if token.startswith("table") and token.endswith("_visited?"):
        table = int(token[5])
        return lambda: w.visited[table]
    raise KeyError(token)


def make_behavior(token: str, w: PickPlaceWorld) -> Behavior:
    """A fresh behavior for one leaf token, bound to world ``w``."""
    if token.endswith("?"):
        return Condition(_condition_check(token, w))
    if token == "localise":
        return TwoTickAction(w, lambda: not w.localised, w.localise)
    if token == "up":
        return TwoTickAction(w, lambda: not w.manipulating and w.head != HEAD_UP, lambda: w.move_head(HEAD_UP))
    if token == "down":
        return TwoTickAction(w, lambda: not w.moving and w.head != HEAD_DOWN, lambda: w.move_head(HEAD_DOWN))
    if token in ARM_ACTIONS:
        configuration = ARM_ACTIONS[token]
        return TwoTickAction(
            w, lambda: w.arm != configuration, lambda: w.move_arm(configuration), FLAG_MANIPULATING
        )
    if token == "pick":
        return TwoTickAction(w, lambda: w.held == NO_CUBE, w.pick, FLAG_MANIPULATING)
    if token == "place":
        return TwoTickAction(w, lambda: w.held != NO_CUBE, w.place, FLAG_MANIPULATING)
    if token in MOVE_ACTIONS:
        target, safe = MOVE_ACTIONS[token]
        return TwoTickAction(w, lambda: w.pose != target, lambda: w.move(target, safe), FLAG_MOVING)
    raise KeyError(token)
