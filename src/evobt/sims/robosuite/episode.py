"""One robosuite episode of a tree, driven by evobt's own tick engine (in robosuite's interpreter).

The leaves are the MuJoCo simulator's behaviors with Tiago's skills
(:func:`evobt.sims.mujoco.behaviors.make_behavior` with :mod:`.skills`); the episode's
limits and its fitness are the MuJoCo task's. One environment is built per cube layout
and reset for every episode (building costs seconds, a reset a few milliseconds).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from evobt.engine.build import build_tree
from evobt.engine.episode import run_episode
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.sims.mujoco.behaviors import make_behavior
from evobt.sims.mujoco.episode import LIMITS
from evobt.sims.mujoco.fitness import episode_cost
from evobt.sims.robosuite import skills
from evobt.sims.robosuite.arena import PaperMapEnv
from evobt.sims.robosuite.world import RobosuiteWorld
from evobt.tasks.pickplace.episode import cube_layouts
from evobt.tasks.pickplace.faults import FAULT_LEVELS

Observer = Callable[[RobosuiteWorld, str], None]
_ENVIRONMENTS: dict[tuple[int, ...], PaperMapEnv] = {}


def environment(layout: list[int]) -> PaperMapEnv:
    key = tuple(layout)
    if key not in _ENVIRONMENTS:
        _ENVIRONMENTS[key] = PaperMapEnv(layout)
    return _ENVIRONMENTS[key]


def play(tree: Tree, layout: list[int], faults: str, stream: RandomStream,
         observer: Observer | None = None,
         wrap_leaf: Callable[[Behavior], Behavior] | None = None) -> tuple[RobosuiteWorld, int]:
    """Run ``tree`` once on a fresh reset of the layout's environment; the world and the ticks used
    (``wrap_leaf`` wraps each leaf's behavior as it is built: a trace watches them so)."""
    w = RobosuiteWorld(environment(layout), FAULT_LEVELS[faults], stream)
    if observer is not None:
        w.observer = lambda label: observer(w, label)
        observer(w, "start")

    def leaf(token: str) -> Behavior:
        behavior = make_behavior(token, w, skills)
        return behavior if wrap_leaf is None else wrap_leaf(behavior)

    root = build_tree(tree, leaf)
    ticks = run_episode(root, LIMITS)
    if observer is not None:
        observer(w, "done" if w.task_done() else "end")
    return w, ticks


@dataclass
class Played:
    """What the parent process reads of an episode (scenario 2: its three layouts)."""

    fitness: float = 0.0
    completed: bool = True
    time: float = 0.0
    ticks: int = 0
    failures: Counter[str] = field(default_factory=Counter)
    injected: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, object]:
        return {"fitness": self.fitness, "completed": self.completed, "time": self.time, "ticks": self.ticks,
                "failures": dict(self.failures), "injected": self.injected}


def robosuite_episode(tree: Tree, scenario: int, faults: str, delta: float, stream: RandomStream,
                      observer: Observer | None = None) -> Played:
    """The episode's fitness, completion, mean task time, ticks and failures, as the MuJoCo task scores them."""
    layouts = cube_layouts(scenario)
    played = Played()
    for layout in layouts:
        w, ticks = play(tree, layout, faults, stream, observer)
        played.fitness -= episode_cost(w, tree_length(tree), delta) / len(layouts)
        played.completed = played.completed and w.task_done()
        played.time += w.time / len(layouts)
        played.ticks += ticks
        played.failures.update(w.failures)
        played.injected.extend(w.faults.injected)
    return played
