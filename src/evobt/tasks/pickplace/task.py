"""The paper's pick-and-place task behind the public :class:`~evobt.tasks.base.Task` protocol."""

from __future__ import annotations

from collections.abc import Mapping

from evobt.engine.episode import EpisodeLimits
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool
from evobt.tasks.fitted.model import TaskShape
from evobt.tasks.fitted.record import EpisodeLog
from evobt.tasks.pickplace import episode
from evobt.tasks.pickplace.abstract import record_state_machine, task_shape
from evobt.tasks.pickplace.behaviors import VOCABULARY, make_behavior
from evobt.tasks.pickplace.faults import FAULT_LEVELS, FaultLevel
from evobt.tasks.pickplace.planning import planning_model
from evobt.tasks.pickplace.pools import default_pool_name, pools
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.simulator import PickPlaceWorld
from evobt.tasks.planning import PlanningModel


class PickPlaceTask:
    """Mobile pick-and-place as a state machine (spec sections 1-6), for one scenario and delta."""

    name = "pickplace"
    vocabulary = VOCABULARY
    fault_levels: Mapping[str, FaultLevel] = FAULT_LEVELS
    default_faults = "stoch3"

    def __init__(self, scenario: int = 1, delta: float = 0.0) -> None:
        PickPlaceSettings(scenario=scenario, delta=delta)
        self.scenario = scenario
        self.delta = float(delta)
        self.planning_model: PlanningModel = planning_model(scenario)

    @property
    def pools(self) -> Mapping[str, Pool]:
        return pools()

    @property
    def default_pool(self) -> str:
        return default_pool_name(self.scenario, self.default_faults)

    def pool_for(self, faults: str) -> str:
        """Scenario 1 at the safety level also offers the safe moves."""
        return default_pool_name(self.scenario, faults)

    def settings(self, faults: str) -> PickPlaceSettings:
        return PickPlaceSettings.of(self.scenario, faults, self.delta)

    def score_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        level = self.fault_levels[faults]
        return episode.score_episode(tree, self.scenario, level, self.delta, stream)

    # ----- what the planner watches: one world of the scenario's first cube layout -----

    def reset(self, faults: FaultLevel, stream: RandomStream) -> PickPlaceWorld:
        return PickPlaceWorld(episode.cube_layouts(self.scenario)[0], faults, stream)

    def make_behavior(self, token: str, world: PickPlaceWorld) -> Behavior:
        return make_behavior(token, world)

    # ----- what a fitted model reads (evobt model fit --task pickplace) -----

    def model_shape(self, faults: str) -> TaskShape:
        return task_shape(self, faults, EpisodeLimits())

    def record_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeLog:
        return record_state_machine(tree, episode.cube_layouts(self.scenario), self.fault_levels[faults],
                                    self.delta, stream)
