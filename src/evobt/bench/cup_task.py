"""The tutorial's task (docs/tasks.md, section 1) as a user writes it: a gripper puts a cup
on a shelf; plain Python leaves, a fitness from the world. The benchmark's tutorial-sized
task; importable as ``evobt.bench.cup_task:CupTask``."""

from __future__ import annotations

from collections.abc import Callable

from evobt.engine import Status
from evobt.genome import Vocabulary, tree_length
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool, SimulatorTask

CUP_TREE = "f( cup_on_shelf? s( grasp place_on_shelf ) )"
"""The tutorial's tree: unless the cup is on the shelf, grasp it and place it."""


class Kitchen:
    """One episode's world. Every random number comes from ``stream``."""

    def __init__(self, slip: float, stream: RandomStream) -> None:
        self.slip, self.stream = slip, stream
        self.holding = self.on_shelf = False
        self.time = 0

    def grasp(self) -> bool:
        self.time += 2
        if self.holding or self.stream.random() < self.slip:
            return False
        self.holding, self.on_shelf = True, False
        return True

    def place_on_shelf(self) -> bool:
        self.time += 1
        self.on_shelf = self.on_shelf or self.holding
        self.holding = False
        return self.on_shelf

    def wave(self) -> bool:
        self.time += 1
        return True


class Leaf:
    """A leaf that finishes in one tick: SUCCESS when ``answer()`` is true, else FAILURE."""

    def __init__(self, answer: Callable[[], bool]) -> None:
        self.answer = answer

    def initialise(self) -> None:
        pass

    def update(self) -> Status:
        return Status.SUCCESS if self.answer() else Status.FAILURE


class CupTask(SimulatorTask):
    name = "cup"
    vocabulary = Vocabulary(("holding?", "cup_on_shelf?"), ("grasp", "place_on_shelf", "wave"))
    pools = {"all": Pool("all", "every leaf", vocabulary)}
    default_pool = "all"
    fault_levels = {"deterministic": 0.0, "slippery": 0.3}
    default_faults = "slippery"

    def reset(self, slip: float, stream: RandomStream) -> Kitchen:
        return Kitchen(slip, stream)

    def make_behavior(self, token: str, kitchen: Kitchen) -> Leaf:
        return Leaf({"holding?": lambda: kitchen.holding, "cup_on_shelf?": lambda: kitchen.on_shelf,
                     "grasp": kitchen.grasp, "place_on_shelf": kitchen.place_on_shelf,
                     "wave": kitchen.wave}[token])

    def outcome(self, kitchen: Kitchen, tree: Tree, ticks: int) -> EpisodeOutcome:
        fitness = 100 * kitchen.on_shelf + 20 * kitchen.holding - tree_length(tree) - kitchen.time
        return EpisodeOutcome(fitness, completed=kitchen.on_shelf, time=kitchen.time, ticks=ticks)
