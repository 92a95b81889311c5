"""Putting a mug into a microwave, written only through the public Task API.

A one-armed robot at a kitchen counter must put the mug into the microwave and close its
door. At the untidy levels the start is often not the tidy one (:mod:`.world`): the mug
may lie on the floor, the plate may still be in the microwave or in the robot's hand, the
door may stand open. At the noisy levels grasps fail and the mug may slip to the floor as
it is put in, so a tree that only knows the tidy start is stuck where the plate is in the
way or the mug is on the floor. The robust example (:data:`SOLVED_TREE`) first gets the
plate into the cupboard, then picks the mug from wherever it lies.

The fitness rewards the mug in the microwave and a closed door, built quickly by a small
tree, with partial credit on the way::

    fitness = 100 * (mug in the microwave) + 100 * (task done: and the door closed)
            + 25 * (holding the mug) - 1 * length - 0.5 * time

with ``time`` the seconds the robot spent (:mod:`.world`). The preconditions and effects of
its actions, for a planner, are data (``planning.toml``).
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Mapping
from importlib import resources

from evobt.engine.leaves import CheckedAction, Condition
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, Vocabulary, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool, SimulatorTask
from evobt.tasks.microwave.world import COUNTER, CUPBOARD, FLOOR, HAND, MICROWAVE, Kitchen, KitchenFaults
from evobt.tasks.planning import PlanningModel, planning_model_from_toml

FAULT_LEVELS: Mapping[str, KitchenFaults] = {
    "deterministic": KitchenFaults(),
    "untidy": KitchenFaults(untidy=True),
    "noisy": KitchenFaults(grasp_fail=0.2, slip=0.1, untidy=True),
    "hard": KitchenFaults(grasp_fail=0.3, slip=0.2, untidy=True),
}

SOLVED_TREE = (
    "f( task_done? s( f( plate_in_cupboard? s( f( holding_plate? s( f( door_open? open_door ) take_plate ) ) "
    "stow_plate ) ) f( mug_in_microwave? s( f( holding_mug? pick_mug pick_mug_from_floor ) "
    "f( door_open? open_door ) put_mug_in ) ) f( door_closed? close_door ) ) )"
)
"""A robust tree: the plate goes to the cupboard first (taken out of the microwave, or
from the hand), then the mug is picked from the counter or, failing that, the floor, and
put in; then the door is closed. A failed grasp or a slip is tried again on the next tick."""

MUG_IN_REWARD, DONE_REWARD, HOLDING_REWARD = 100.0, 100.0, 25.0
LENGTH_COST, TIME_COST = 1.0, 0.5

CONDITIONS: dict[str, Callable[[Kitchen], bool]] = {
    "task_done?": Kitchen.task_done,
    "mug_in_microwave?": lambda kitchen: kitchen.mug == MICROWAVE,
    "door_closed?": lambda kitchen: not kitchen.door_open,
    "door_open?": lambda kitchen: kitchen.door_open,
    "holding_mug?": lambda kitchen: kitchen.mug == HAND,
    "holding_plate?": lambda kitchen: kitchen.plate == HAND,
    "plate_in_cupboard?": lambda kitchen: kitchen.plate == CUPBOARD,
    "hand_empty?": lambda kitchen: kitchen.hand_empty,
    "mug_on_counter?": lambda kitchen: kitchen.mug == COUNTER,
    "mug_on_floor?": lambda kitchen: kitchen.mug == FLOOR,
    "plate_in_microwave?": lambda kitchen: kitchen.plate == MICROWAVE,
    "microwave_empty?": lambda kitchen: kitchen.microwave_empty,
}

ACTIONS: dict[str, tuple[Callable[[Kitchen], bool], Callable[[Kitchen], bool], Callable[[Kitchen], bool]]] = {
    # name: (done already, possible, perform)
    "pick_mug": (lambda k: k.mug == HAND, lambda k: k.can_grasp_mug(COUNTER), lambda k: k.grasp_mug(COUNTER)),
    "pick_mug_from_floor": (lambda k: k.mug == HAND, lambda k: k.can_grasp_mug(FLOOR), lambda k: k.grasp_mug(FLOOR)),
    "put_mug_in": (lambda k: k.mug == MICROWAVE, Kitchen.can_put_mug_in, Kitchen.put_mug_in),
    "take_plate": (lambda k: k.plate == HAND, Kitchen.can_take_plate, Kitchen.take_plate),
    "stow_plate": (lambda k: k.plate == CUPBOARD, Kitchen.can_stow_plate, Kitchen.stow_plate),
    "open_door": (lambda k: k.door_open, lambda k: k.can_move_door(True), lambda k: k.move_door(True)),
    "close_door": (lambda k: not k.door_open, lambda k: k.can_move_door(False), lambda k: k.move_door(False)),
}


def _data(file: str) -> str:
    return resources.files("evobt.tasks.microwave").joinpath(file).read_text(encoding="utf-8")


def _pools() -> dict[str, Pool]:
    return {
        name: Pool(name, entry["description"], Vocabulary(tuple(entry["conditions"]), tuple(entry["actions"])))
        for name, entry in tomllib.loads(_data("pools.toml")).items()
    }


def kitchen_fitness(kitchen: Kitchen, length: int) -> float:
    return (
        MUG_IN_REWARD * (kitchen.mug == MICROWAVE)
        + DONE_REWARD * kitchen.task_done()
        + HOLDING_REWARD * (kitchen.mug == HAND)
        - LENGTH_COST * length
        - TIME_COST * kitchen.time
    )


class MicrowaveTask(SimulatorTask):
    """The mug into the microwave: a :class:`~evobt.tasks.base.SimulatorTask` of its own."""

    name = "microwave"
    vocabulary = Vocabulary(tuple(CONDITIONS), tuple(ACTIONS))
    default_pool = "necessary"
    fault_levels = FAULT_LEVELS
    default_faults = "noisy"
    fitness_threshold = 150.0
    """A run has learnt the task once its best fitness reaches this: the task done (200 less
    the tree's length and time); the mug in with the door open earns 100 at most."""

    def __init__(self) -> None:
        self.pools = _pools()
        self.planning_model: PlanningModel = planning_model_from_toml(_data("planning.toml"),
                                                                      "microwave planning.toml")

    def noise_free(self, faults: str) -> bool:
        return self.fault_levels[faults].noise_free

    def reset(self, faults: KitchenFaults, stream: RandomStream) -> Kitchen:
        return Kitchen(faults, stream)

    def make_behavior(self, token: str, world: Kitchen) -> Behavior:
        if token in CONDITIONS:
            check = CONDITIONS[token]
            return Condition(lambda: check(world))
        done, possible, perform = ACTIONS[token]
        return CheckedAction(lambda: done(world), lambda: possible(world), lambda: perform(world), world.refuse)

    def outcome(self, world: Kitchen, tree: Tree, ticks: int) -> EpisodeOutcome:
        return EpisodeOutcome(kitchen_fitness(world, tree_length(tree)), world.task_done(), world.time, ticks)
