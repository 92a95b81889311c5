"""The paper's fitness (spec section 5): minus a cost read at the end of an episode."""

from __future__ import annotations

from dataclasses import dataclass

from evobt.tasks.pickplace.simulator import NO_CUBE, PickPlaceWorld


@dataclass(frozen=True)
class CostWeights:
    """Weights of the cost terms; the defaults are the paper's Table II."""

    length: float = 0.5
    cube_goal: float = 10.0
    localisation: float = 1.0
    robot_cube: float = 2.0
    time: float = 0.1
    not_completed: float = 300.0
    cube_at_goal: float = 100.0
    cube_held: float = 50.0


def episode_cost(w: PickPlaceWorld, length: int, delta: float, weights: CostWeights = CostWeights()) -> float:
    """Cost of an episode's final state; ``delta`` weighs the sum of failure probabilities."""
    goal_distance = w.total_goal_distance()
    robot_cube = 0.0
    for distance in w.robot_cube_distance:
        robot_cube += distance
    cost = (
        weights.length * length
        + weights.cube_goal * goal_distance**2
        + weights.localisation * w.loc_error**2
        + weights.robot_cube * robot_cube**2
        + weights.time * w.time
    ) + delta * w.failure_sum
    if goal_distance != 0.0:
        cost += weights.not_completed
        for cube, distance in enumerate(w.goal_distance):
            if distance == 0.0:
                cost -= weights.cube_at_goal
            if w.held != NO_CUBE and w.held == cube:
                cost -= weights.cube_held
    return cost
