"""The brick world: the bricks of a tower, a table, a goal spot and a gripper, as plain state.

Every brick is somewhere: ``TABLE`` (its own spot on the table), ``GOAL`` (standing on
the goal spot), on top of another brick (that brick's name), or ``HELD`` in the gripper.
A brick is *clear* when nothing stands on it and it is not held.

An episode starts with every brick on its table spot, unless the level is *cluttered*:
then one brick, drawn from the episode's stream, starts on the goal spot or on another
brick, drawn too (two draws, before any action).

Transitions return whether they succeeded and add their duration to ``time``. A
transition whose preconditions do not hold fails at once, draws nothing and takes
``REFUSED_TIME``. Otherwise it draws exactly one number ``p`` from the episode's stream
(only at a level with that fault; a level without it draws nothing):

- pick a clear brick with an empty gripper: fails when ``p < pick_fail`` (the brick
  stays where it was), else the brick is held;
- place the held brick on the goal spot (when free) or on another clear brick: the
  brick slips and falls back to its table spot when ``p < slip``, else it stands there.

Putting the held brick down on its table spot always succeeds and draws nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from evobt.rng import RandomStream

TOWER = ("blue", "green", "red")
"""The three-brick tower, bottom first: blue on the goal spot, green on blue, red on green."""

TABLE, GOAL, HELD = "table", "goal", "held"
PICK_TIME, PLACE_TIME, REFUSED_TIME = 4.0, 3.0, 1.0


@dataclass(frozen=True)
class BrickFaults:
    """How often a grasp fails, how often a placed brick slips off, and whether the
    episode starts with a brick out of place."""

    pick_fail: float = 0.0
    slip: float = 0.0
    cluttered: bool = False

    @property
    def noise_free(self) -> bool:
        """Every episode is the same: no faults and the nominal start."""
        return self.pick_fail == 0.0 and self.slip == 0.0 and not self.cluttered


def support(tower: tuple[str, ...], brick: str) -> str:
    """Where ``brick`` stands in the finished tower: the goal spot or the brick below it."""
    index = tower.index(brick)
    return tower[index - 1] if index else GOAL


@dataclass
class BrickWorld:
    """The state of one episode; ``where`` given empty means the level's start."""

    faults: BrickFaults
    stream: RandomStream
    tower: tuple[str, ...] = TOWER
    where: dict[str, str] = field(default_factory=dict)
    time: float = 0.0

    def __post_init__(self) -> None:
        if not self.where:
            self.where = dict.fromkeys(self.tower, TABLE)
            if self.faults.cluttered:
                self._misplace_one()

    def _misplace_one(self) -> None:
        brick = self.stream.choice(self.tower)
        self.where[brick] = self.stream.choice((GOAL, *(other for other in self.tower if other != brick)))

    # ----- what holds -----

    @property
    def held(self) -> str | None:
        for brick, place in self.where.items():
            if place == HELD:
                return brick
        return None

    def holding(self) -> bool:
        return HELD in self.where.values()

    def hand_empty(self) -> bool:
        return HELD not in self.where.values()

    def clear(self, brick: str) -> bool:
        return self.where[brick] != HELD and brick not in self.where.values()

    def goal_free(self) -> bool:
        return GOAL not in self.where.values()

    def tower_height(self) -> int:
        """How many bricks of the tower stand in place, counted from the bottom."""
        below = GOAL
        for height, brick in enumerate(self.tower):
            if self.where[brick] != below:
                return height
            below = brick
        return len(self.tower)

    def tower_done(self) -> bool:
        """Whether every brick stands in place (:meth:`tower_height` is the whole tower)."""
        below = GOAL
        for brick in self.tower:
            if self.where[brick] != below:
                return False
            below = brick
        return True

    # ----- transitions -----

    def _fails(self, probability: float) -> bool:
        return probability > 0.0 and self.stream.random() < probability

    def pick(self, brick: str) -> bool:
        if self.holding() or not self.clear(brick):
            self.time += REFUSED_TIME
            return False
        self.time += PICK_TIME
        if self._fails(self.faults.pick_fail):
            return False
        self.where[brick] = HELD
        return True

    def place(self, target: str) -> bool:
        """Place the held brick at ``GOAL`` or on the brick named ``target``."""
        brick = self.held
        free = self.goal_free() if target == GOAL else target != brick and self.clear(target)
        if brick is None or not free:
            self.time += REFUSED_TIME
            return False
        self.time += PLACE_TIME
        if self._fails(self.faults.slip):
            self.where[brick] = TABLE
            return False
        self.where[brick] = target
        return True

    def put_down(self) -> bool:
        """Put the held brick back on its table spot; it never slips there."""
        brick = self.held
        if brick is None:
            self.time += REFUSED_TIME
            return False
        self.time += PLACE_TIME
        self.where[brick] = TABLE
        return True
