"""The leaves of the brick task, bound to a :class:`BrickWorld`.

Conditions read the world afresh at every tick. Actions take two ticks, like the
paper's: ticked while not RUNNING, an action first forgets its last result if its
*reset rule* holds; with nothing remembered it starts (RUNNING), on the next tick it
performs its transition and remembers the result, and after that it repeats the
result without acting until its reset rule forgets it. The reset rules:

- ``pick_<brick>``: that brick is not held (so a failed grasp is retried, and so is a
  brick that was put somewhere and must be picked again);
- ``place_at_goal``, ``place_on_<brick>``, ``put_down``: some brick is held.

An action that repeats an old success does not act; that is why a tree needs
conditions to know which step of the tower it is at.
"""

from __future__ import annotations

from collections.abc import Callable

from evobt.engine.leaves import Condition
from evobt.engine.status import Status
from evobt.genome.tokens import Vocabulary
from evobt.tasks.bricks.world import BRICKS, GOAL, HELD, TOWER, BrickWorld


class TwoTickAction:
    """Start on one tick, act on the next, then repeat the result until reset."""

    __slots__ = ("memory", "perform", "reset_rule")

    def __init__(self, reset_rule: Callable[[], bool], perform: Callable[[], bool]) -> None:
        self.reset_rule = reset_rule
        self.perform = perform
        self.memory = Status.INVALID

    def initialise(self) -> None:
        if self.reset_rule():
            self.memory = Status.INVALID

    def update(self) -> Status:
        if self.memory == Status.INVALID:
            self.memory = Status.RUNNING
        elif self.memory == Status.RUNNING:
            self.memory = Status.SUCCESS if self.perform() else Status.FAILURE
        return self.memory


ON = {f"{top}_on_{bottom}?": (top, bottom) for top in BRICKS for bottom in BRICKS if top != bottom}
AT_GOAL = {f"{brick}_at_goal?": brick for brick in BRICKS}
PICK = {f"pick_{brick}": brick for brick in BRICKS}
PLACE = {"place_at_goal": GOAL, **{f"place_on_{brick}": brick for brick in BRICKS}}

VOCABULARY = Vocabulary(
    ("tower_done?", "holding?", *AT_GOAL, *ON),
    (*PICK, *PLACE, "put_down"),
)
"""Every leaf of the task: 11 conditions and 8 actions."""


def _question(token: str, world: BrickWorld) -> Callable[[], bool]:
    where = world.where
    if token == "tower_done?":
        return lambda: world.tower_height() == len(TOWER)
    if token == "holding?":
        return lambda: world.held is not None
    if token in AT_GOAL:
        brick = AT_GOAL[token]
        return lambda: where[brick] == GOAL
    top, bottom = ON[token]
    return lambda: where[top] == bottom


def make_behavior(token: str, world: BrickWorld) -> Condition | TwoTickAction:
    """A fresh behavior for one leaf of :data:`VOCABULARY` (others are a KeyError)."""
    if token.endswith("?"):
        return Condition(_question(token, world))

    def holding() -> bool:
        return world.held is not None

    if token in PICK:
        brick = PICK[token]
        return TwoTickAction(lambda: world.where[brick] != HELD, lambda: world.pick(brick))
    if token in PLACE:
        target = PLACE[token]
        return TwoTickAction(holding, lambda: world.place(target))
    if token == "put_down":
        return TwoTickAction(holding, world.put_down)
    raise KeyError(token)
