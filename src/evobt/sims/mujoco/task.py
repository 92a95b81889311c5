"""Pick-and-place in MuJoCo physics as a task of the Task API (``--task mujoco``).

The same vocabulary, pools, scenarios and planning model as the state machine
(:class:`~evobt.tasks.pickplace.task.PickPlaceTask`); each episode is played in the
physics simulator instead, and scored with the paper's fitness read from the physics.

Fault levels: the paper's deterministic and stoch1 to stoch4, each injected into the
physics as :mod:`.faults` says. The safety level is left out: its safe moves would
drive the very path of the normal ones with faults switched off, so a tree learnt here
would take them for free, where the state machine charges them a 15 m detour.

Every random number comes from the stream given to :meth:`MujocoTask.score_episode`
(fault draws directly, sensor and odometry noise from a generator seeded by it), so
episode ``k`` is the same for every tree and in every process. The task object holds
only its scenario and delta, so it pickles and reaches worker processes.
"""

from __future__ import annotations

from collections.abc import Mapping

from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.sims.mujoco.abstract import record_mujoco
from evobt.sims.mujoco.episode import LIMITS, play_mujoco
from evobt.sims.mujoco.fitness import episode_cost
from evobt.tasks.base import EpisodeOutcome, Pool
from evobt.tasks.fitted.model import TaskShape
from evobt.tasks.fitted.record import EpisodeLog
from evobt.tasks.pickplace.abstract import task_shape
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.episode import cube_layouts
from evobt.tasks.pickplace.faults import FAULT_LEVELS, FaultLevel
from evobt.tasks.pickplace.planning import planning_model
from evobt.tasks.pickplace.pools import default_pool_name, pools
from evobt.tasks.pickplace.simulator import PickPlaceWorld
from evobt.tasks.pickplace.task import PickPlaceTask
from evobt.tasks.planning import PlanningModel

MODELLED_LEVELS = ("deterministic", "stoch1", "stoch2", "stoch3", "stoch4")


class MujocoTask:
    """Mobile pick-and-place in MuJoCo, for one scenario (1 to 3) and delta."""

    name = "mujoco"
    vocabulary = VOCABULARY
    fault_levels: Mapping[str, FaultLevel] = {level: FAULT_LEVELS[level] for level in MODELLED_LEVELS}
    default_faults = "stoch3"

    def __init__(self, scenario: int = 1, delta: float = 0.0) -> None:
        self._planner = PickPlaceTask(scenario, delta)
        self.scenario = self._planner.scenario
        self.delta = self._planner.delta

    @property
    def pools(self) -> Mapping[str, Pool]:
        return pools()

    @property
    def default_pool(self) -> str:
        return default_pool_name(self.scenario, self.default_faults)

    def pool_for(self, faults: str) -> str:
        return default_pool_name(self.scenario, faults)

    @property
    def planning_model(self) -> PlanningModel:
        return planning_model(self.scenario)

    def score_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        """One physics episode; scenario 2 plays its three layouts in turn on one stream and
        averages their fitness, as the state machine does."""
        level = self.fault_levels[faults]
        layouts = cube_layouts(self.scenario)
        length = tree_length(tree)
        fitness, time, ticks, completed = 0.0, 0.0, 0, True
        for layout in layouts:
            world, used = play_mujoco(tree, layout, level, stream)
            fitness -= episode_cost(world, length, self.delta) / len(layouts)
            completed = completed and world.task_done()
            time += world.time
            ticks += used
        return EpisodeOutcome(fitness, completed, time / len(layouts), ticks)

    # ----- what a fitted model reads (evobt model fit --task mujoco) -----

    def model_shape(self, faults: str) -> TaskShape:
        return task_shape(self, faults, LIMITS)

    def record_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeLog:
        return record_mujoco(tree, cube_layouts(self.scenario), self.fault_levels[faults], self.delta, stream)

    # ----- what the planner watches: the state machine, whose preconditions and effects are the same -----

    @property
    def planning_task(self) -> PickPlaceTask:
        """The state machine, whose episodes the planner plays to repair its plan."""
        return self._planner

    def reset(self, faults: FaultLevel, stream: RandomStream) -> PickPlaceWorld:
        return self._planner.reset(faults, stream)

    def make_behavior(self, token: str, world: PickPlaceWorld) -> Behavior:
        return self._planner.make_behavior(token, world)
