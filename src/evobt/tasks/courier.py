"""A courier robot carries a parcel from a table to a shelf, written on the public Task API.

The parcel may lie on the floor instead of the table at the start (``floor`` and the
noisy levels), and may slip from the gripper to the floor on the way to the shelf
(``slips`` and the noisy levels); at ``noisy`` a pick also fails now and then by chance.
``pick`` takes the parcel from the table and ``pick_from_floor`` from the floor.

Its planning model is written as a user would write it from the robot's point of view:
``pick`` needs the robot at the table, and nothing says the parcel must be on it (no
condition could say so). So where the parcel lies on the floor, ``pick`` fails with every
declared need holding, as a fault would make it fail; only the world's state, which
``pick_from_floor``'s need (``parcel_on_floor?``, made true by the world alone) names,
tells the two apart. :data:`SOLVED_TREE` is the robust hand-written tree.

The fitness pays for the parcel on the shelf, gives a little for holding it, and charges
the tree's length and the seconds spent::

    fitness = 100 * (on the shelf) + 20 * (in hand) - length - time
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from evobt.engine.leaves import Condition, TwoTickAction
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, Vocabulary, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool, SimulatorTask
from evobt.tasks.planning import ActionRule, PlanningModel

TABLE, SHELF, FLOOR, HAND, DOCK = "table", "shelf", "floor", "hand", "dock"
MOVE_S, PICK_S, FLOOR_PICK_S, PLACE_S = 5, 2, 4, 1


@dataclass(frozen=True)
class CourierFaults:
    """How unpredictable a level is: chances of a floor start, a slip per carry, a failed pick."""

    floor_start: float = 0.0
    slip: float = 0.0
    pick_fail: float = 0.0

    @property
    def noise_free(self) -> bool:
        return not (self.floor_start or self.slip or self.pick_fail)


FAULT_LEVELS = {
    "deterministic": CourierFaults(),
    "floor": CourierFaults(floor_start=0.3),
    "slips": CourierFaults(slip=0.25),
    "noisy": CourierFaults(floor_start=0.3, slip=0.2, pick_fail=0.1),
}


class Depot:
    """One episode's world: where the robot stands and where the parcel lies; every random
    number comes from ``stream``."""

    def __init__(self, faults: CourierFaults, stream: RandomStream) -> None:
        self.faults, self.stream = faults, stream
        self.robot = DOCK
        self.parcel = FLOOR if stream.random() < faults.floor_start else TABLE
        self.time = 0

    def go_to(self, place: str) -> bool:
        self.time += MOVE_S
        self.robot = place
        if place == SHELF and self.parcel == HAND and self.stream.random() < self.faults.slip:
            self.parcel = FLOOR
        return True

    def pick_from(self, where: str) -> bool:
        self.time += PICK_S if where == TABLE else FLOOR_PICK_S
        if self.parcel != where or (where == TABLE and self.robot != TABLE):
            return False
        if self.stream.random() < self.faults.pick_fail:
            return False
        self.parcel = HAND
        return True

    def place(self) -> bool:
        self.time += PLACE_S
        if self.robot != SHELF or self.parcel != HAND:
            return False
        self.parcel = SHELF
        return True


CONDITIONS: dict[str, Callable[[Depot], bool]] = {
    "parcel_on_shelf?": lambda depot: depot.parcel == SHELF,
    "holding?": lambda depot: depot.parcel == HAND,
    "parcel_on_floor?": lambda depot: depot.parcel == FLOOR,
    "at_table?": lambda depot: depot.robot == TABLE,
    "at_shelf?": lambda depot: depot.robot == SHELF,
}
ACTIONS: dict[str, tuple[Callable[[Depot], bool], Callable[[Depot], bool]]] = {
    # name: (forget the last result when this holds, perform)
    "go_to_table": (lambda depot: depot.robot != TABLE, lambda depot: depot.go_to(TABLE)),
    "go_to_shelf": (lambda depot: depot.robot != SHELF, lambda depot: depot.go_to(SHELF)),
    "pick": (lambda depot: depot.parcel != HAND, lambda depot: depot.pick_from(TABLE)),
    "pick_from_floor": (lambda depot: depot.parcel != HAND, lambda depot: depot.pick_from(FLOOR)),
    "place": (lambda depot: depot.parcel != SHELF, Depot.place),
}

PLANNING_MODEL = PlanningModel(goal=("parcel_on_shelf?",), rules=(
    ActionRule("go_to_table", makes_true=("at_table?",), makes_false=("at_shelf?",)),
    ActionRule("go_to_shelf", makes_true=("at_shelf?",), makes_false=("at_table?",)),
    ActionRule("pick", needs=("at_table?",), makes_true=("holding?",)),
    ActionRule("pick_from_floor", needs=("parcel_on_floor?",), makes_true=("holding?",),
               makes_false=("parcel_on_floor?",)),
    ActionRule("place", needs=("holding?", "at_shelf?"), makes_true=("parcel_on_shelf?",), makes_false=("holding?",)),
))

SOLVED_TREE = (
    "f( parcel_on_shelf? s( f( holding? s( parcel_on_floor? pick_from_floor ) s( f( at_table? go_to_table ) pick ) ) "
    "f( at_shelf? go_to_shelf ) place ) )"
)
"""The robust tree: the parcel is picked from the floor where it lies there, else from the
table; a failed pick or a slip is put right on the next tick."""


class CourierTask(SimulatorTask):
    """The parcel onto the shelf: a :class:`~evobt.tasks.base.SimulatorTask` of its own."""

    name = "courier"
    vocabulary = Vocabulary(tuple(CONDITIONS), tuple(ACTIONS))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    planning_model = PLANNING_MODEL

    def noise_free(self, faults: str) -> bool:
        return self.fault_levels[faults].noise_free

    def reset(self, faults: CourierFaults, stream: RandomStream) -> Depot:
        return Depot(faults, stream)

    def make_behavior(self, token: str, world: Depot) -> Behavior:
        if token in CONDITIONS:
            check = CONDITIONS[token]
            return Condition(lambda: check(world))
        forget, perform = ACTIONS[token]
        return TwoTickAction(lambda: forget(world), lambda: perform(world))

    def outcome(self, world: Depot, tree: Tree, ticks: int) -> EpisodeOutcome:
        on_shelf = world.parcel == SHELF
        fitness = 100.0 * on_shelf + 20.0 * (world.parcel == HAND) - tree_length(tree) - world.time
        return EpisodeOutcome(fitness, on_shelf, world.time, ticks)
