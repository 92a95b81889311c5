"""The paper's task seen as a fitted model sees it: abstract states and recorded episodes.

An abstract state holds the vocabulary's eleven conditions (0 or 1), then what the
actions' restart rules read and the conditions do not tell: the named pose the robot
stands at (``place``, -1 between poses), the head (0 down, 1 up, 2 between), the arm's
named configuration (the simulator's codes, -1 none), the held cube (-1 none), and the
flags that arm and move actions raise while they run (``manipulating``, ``moving``: the
restart rules of ``up`` and ``down`` read them). The
state machine reads them from its world (:func:`state_machine_observer`); MuJoCo reads
the same names from the physics (:mod:`evobt.sims.mujoco.abstract`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.fitted.model import TaskShape
from evobt.tasks.fitted.record import EpisodeLog, Observation, Observe, PartLog, recording
from evobt.tasks.pickplace.behaviors import CONDITIONS, VOCABULARY, _condition_check, make_behavior
from evobt.tasks.pickplace.faults import FaultLevel
from evobt.tasks.pickplace.fitness import CostWeights, episode_cost
from evobt.tasks.pickplace.simulator import PickPlaceWorld

FEATURES = (*CONDITIONS, "place", "head", "arm", "held", "manipulating", "moving")
WEIGHTS = CostWeights()


def task_shape(task: object, faults: str, limits: EpisodeLimits) -> TaskShape:
    """The paper's task's vocabulary, pools, limits and fitness weights for a fit."""
    pools = {name: (pool.description, pool.leaves) for name, pool in task.pools.items()}  # type: ignore[attr-defined]
    return TaskShape(FEATURES, VOCABULARY, pools, task.pool_for(faults), limits,  # type: ignore[attr-defined]
                     WEIGHTS.length, WEIGHTS.time)


def state_machine_observer(w: PickPlaceWorld, delta: float) -> Observe:
    checks = [_condition_check(token, w) for token in CONDITIONS]

    def observe() -> Observation:
        state = (*(int(check()) for check in checks), w.pose, w.head, w.arm, w.held, int(w.manipulating), int(w.moving))
        cost = episode_cost(w, 0, delta) - WEIGHTS.time * w.time
        return Observation(state, cost, w.task_done(), w.time)

    return observe


def record_state_machine(tree: Tree, layouts: Sequence[list[int]], faults: FaultLevel, delta: float,
                         stream: RandomStream) -> EpisodeLog:
    """A state-machine episode recorded step by step (its outcomes are those of scoring it)."""
    parts: list[PartLog] = []
    fitness = 0.0
    completed = True
    length = tree_length(tree)
    for layout in layouts:
        w = PickPlaceWorld(layout, faults, stream)
        observe = state_machine_observer(w, delta)
        part = PartLog(observe())
        root = build_tree(tree, _recorded(lambda token, w=w: make_behavior(token, w), observe, part))
        run_episode(root, EpisodeLimits())
        part.end = observe()
        parts.append(part)
        fitness -= episode_cost(w, length, delta) / len(layouts)
        completed = completed and w.task_done()
    return EpisodeLog(parts, fitness, completed)


def _recorded(make: Callable[[str], Behavior], observe: Observe, part: PartLog) -> Callable[[str], Behavior]:
    return lambda token: recording(token, make(token), observe, part)
