"""The paper's fitness (spec section 5) read from the physics at the end of an episode.

The terms and weights are those of :mod:`evobt.tasks.pickplace.fitness`, so the two
simulators' fitness values compare; only where they are read from differs:

- tree length, and the task time in simulated seconds;
- cube-goal distance: 0 for a cube resting at the goal (the 12 cm disc that completes the
  task), else the 3-D distance from the cube's centre to the goal point, as the state
  machine's cube pose would give;
- localisation error: the distance from the filter's estimate to the true base position;
- robot-cube distance: from the true base position to each cube, in the plane;
- the failure sum: the probabilities of the injected faults, added as the state machine
  adds them;
- not completed: +300, -100 for each cube at the goal, -50 while a cube is held.
"""

from __future__ import annotations

import math

from evobt.sims.mujoco.world import MujocoWorld
from evobt.tasks.pickplace import world as layout
from evobt.tasks.pickplace.fitness import CostWeights


def goal_distances(w: MujocoWorld) -> list[float]:
    distances = []
    for cube in range(len(w.cubes)):
        at_goal = w.cube_at_goal(cube) and w.held_cube() != cube
        distances.append(0.0 if at_goal else math.dist(w.cube_position(cube), layout.CUBE_GOAL))
    return distances


PAPER_WEIGHTS = CostWeights()


def episode_cost(w: MujocoWorld, length: int, delta: float, weights: CostWeights = PAPER_WEIGHTS) -> float:
    """Cost of an episode's final physical state; ``delta`` weighs the sum of injected failure probabilities."""
    distances = goal_distances(w)
    goal_distance = sum(distances)
    x, y, _ = w.robot.pose()
    ex, ey, _ = w.filter.estimate()
    robot_cube = sum(math.hypot(p[0] - x, p[1] - y) for p in map(w.cube_position, range(len(w.cubes))))
    cost = (
        weights.length * length
        + weights.cube_goal * goal_distance**2
        + weights.localisation * math.hypot(ex - x, ey - y) ** 2
        + weights.robot_cube * robot_cube**2
        + weights.time * w.time
    ) + delta * w.faults.failure_sum
    if goal_distance != 0.0:
        cost += weights.not_completed
        cost -= weights.cube_at_goal * distances.count(0.0)
        if w.held_cube() is not None:
            cost -= weights.cube_held
    return cost
