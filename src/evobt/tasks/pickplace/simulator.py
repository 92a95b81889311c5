"""The state-machine simulator of the paper's pick-and-place task (spec sections 3, 4).

One :class:`PickPlaceWorld` is one episode of one cube layout. Transitions change the
state, add their time, draw their failures from the episode's random stream and then
refresh the *feedback* (localisation estimate and error, held cube pose, cube-goal and
robot-cube distances) that the fitness and some conditions read.

Random draws, in order, are part of the contract with the compiled evaluator:
localise, move, pick and place first draw the failure number ``p``; then come the
move's own estimate draws (x, y), then the feedback update's (estimate x, y, then the
held cube's x, y, z). Head moves draw nothing.

The reference code aliases a cube's feedback pose with its spawn pose: while aliased,
carrying the cube moves its "spawn" too, so a dropped cube stays where it was last seen.
An arm move that drops the cube re-aliases the two; a drop while moving, or a place,
copies. :attr:`spawn_aliased` keeps that behaviour exact.
"""

from __future__ import annotations

import math

from evobt.rng import RandomStream
from evobt.tasks.pickplace import world
from evobt.tasks.pickplace.faults import FaultLevel

HEAD_DOWN, HEAD_UP = 0, 1
ARM_STRETCHED, ARM_TUCKED, ARM_UP, ARM_DOWN, ARM_PICK, ARM_PLACE = range(6)
NO_CUBE = -1


def _distance2(ax: float, ay: float, bx: float, by: float) -> float:
    dx = ax - bx
    dy = ay - by
    return math.sqrt(dx * dx + dy * dy)


def _distance3(a: list[float], b: tuple[float, float, float]) -> float:
    dx = a[0] - b[0]
    dy = a[1] - b[1]
    dz = a[2] - b[2]
    return math.sqrt(dx * dx + dy * dy + dz * dz)


class PickPlaceWorld:
    """State, feedback and transitions of one episode."""

    def __init__(self, cube_spawns: list[int], faults: FaultLevel, stream: RandomStream) -> None:
        self.faults = faults
        self.stream = stream
        self.localised = False
        self.head = HEAD_DOWN
        self.arm = ARM_STRETCHED
        self.pose = world.SPAWN
        self.x, self.y = world.POSES[world.SPAWN]
        self.held = NO_CUBE
        self.visited = [False, False, False]
        self.manipulating = False
        self.moving = False
        self.time = 0.0
        self.failure_sum = 0.0
        self.est_x, self.est_y = world.INITIAL_ESTIMATE
        self.loc_error = _distance2(self.est_x, self.est_y, self.x, self.y)
        self.cubes = [list(world.CUBE_SPAWNS[k]) for k in cube_spawns]
        self.spawns = [list(world.CUBE_SPAWNS[k]) for k in cube_spawns]
        self.spawn_aliased = [True] * len(cube_spawns)
        self.goal_distance = [_distance3(cube, world.CUBE_GOAL) for cube in self.cubes]
        self.robot_cube_distance = [_distance2(cube[0], cube[1], self.x, self.y) for cube in self.cubes]

    # ----- what conditions and the fitness read -----

    def cube_at_goal(self, cube: int) -> bool:
        if cube >= len(self.cubes):
            return False
        position = self.cubes[cube]
        goal = world.CUBE_GOAL
        return position[0] == goal[0] and position[1] == goal[1] and position[2] == goal[2]

    def total_goal_distance(self) -> float:
        total = 0.0
        for distance in self.goal_distance:
            total += distance
        return total

    def task_done(self) -> bool:
        return self.total_goal_distance() == 0.0

    # ----- feedback -----

    def update_feedback(self) -> None:
        stream = self.stream
        if self.localised:
            self.est_x = self.x + stream.random() * 0.1
            self.est_y = self.y + stream.random() * 0.1
        else:
            self.est_x = self.est_x + stream.uniform(1.5, 2.5)
            self.est_y = self.est_y + stream.uniform(1.5, 2.5)
        self.loc_error = _distance2(self.est_x, self.est_y, self.x, self.y)
        if self.held != NO_CUBE:
            ax, ay = world.heading(self.pose)
            cube = self.cubes[self.held]
            cube[0] = (self.x + world.HELD_CUBE_OFFSET_M * ax) + stream.uniform(-0.1, 0.1)
            cube[1] = (self.y + world.HELD_CUBE_OFFSET_M * ay) + stream.uniform(-0.1, 0.1)
            cube[2] = stream.uniform(1.3, 1.4)
            if self.spawn_aliased[self.held]:
                self.spawns[self.held][:] = cube
        for index, cube in enumerate(self.cubes):
            self.goal_distance[index] = _distance3(cube, world.CUBE_GOAL)
            self.robot_cube_distance[index] = _distance2(self.x, self.y, cube[0], cube[1])

    def _drop_while_moving(self) -> None:
        cube = self.held
        self.cubes[cube] = list(self.spawns[cube])
        self.spawn_aliased[cube] = False
        self.held = NO_CUBE

    def _drop_by_arm(self) -> None:
        cube = self.held
        self.cubes[cube] = list(self.spawns[cube])
        self.spawn_aliased[cube] = True
        self.held = NO_CUBE

    # ----- transitions -----

    def localise(self) -> bool:
        p = self.stream.random()
        if p < self.faults.locfail:
            self.localised = False
            self.failure_sum += self.faults.locfail
        else:
            self.localised = True
        self.update_feedback()
        self.time += 7.0
        return self.localised

    def move_head(self, head: int) -> bool:
        self.head = head
        self.time += 2.0
        return True

    def move_arm(self, configuration: int) -> bool:
        self.arm = configuration
        self.time += 3.0
        if self.held != NO_CUBE:
            self._drop_by_arm()
        self.update_feedback()
        return True

    def ready_to_move(self) -> bool:
        return self.localised and self.head == HEAD_UP and (self.arm == ARM_TUCKED or self.arm == ARM_PICK)

    def move(self, target: int, safe: bool = False) -> bool:
        start_x, start_y = self.est_x, self.est_y
        p = self.stream.random()
        if safe:
            p = 1.0
        drop = self.faults.drop if self.held != NO_CUBE else 0.0
        lost = self.faults.lost
        success = False
        if self.pose == target:
            success = True
        elif self.ready_to_move():
            target_x, target_y = world.POSES[target]
            half_x = (target_x + start_x) / 2
            half_y = (target_y + start_y) / 2
            if p < drop * lost:
                self._stop_half_way(half_x, half_y)
                self._lose_localisation()
                self._drop_while_moving()
                self.failure_sum += drop * lost
            elif p - drop * lost < (1.0 - lost) * drop:
                self._stop_half_way(half_x, half_y)
                self._drop_while_moving()
                self.failure_sum += (1.0 - lost) * drop
            elif p - drop < lost * (1.0 - drop):
                self._stop_half_way(half_x, half_y)
                self._lose_localisation()
                self.failure_sum += lost * (1.0 - drop)
            else:
                success = True
                self.pose = target
                self.x, self.y = target_x, target_y
                self._estimate_at_pose()
        travelled = _distance2(self.x, self.y, start_x, start_y) + (world.SAFE_DETOUR_M if safe else 0.0)
        self.time += travelled / world.VELOCITY
        self.update_feedback()
        return success

    def _stop_half_way(self, half_x: float, half_y: float) -> None:
        self.pose = world.ELSEWHERE
        self.x, self.y = half_x, half_y

    def _lose_localisation(self) -> None:
        self._estimate_at_pose()
        self.localised = False

    def _estimate_at_pose(self) -> None:
        self.est_x = self.x + self.stream.random() * 0.1
        self.est_y = self.y + self.stream.random() * 0.1

    def _at_table_ready(self, arm: int, tables: tuple[int, ...]) -> bool:
        return self.localised and self.head == HEAD_DOWN and self.arm == arm and self.pose in tables

    def pick(self) -> bool:
        p = self.stream.random()
        success = False
        nearest = min(self.robot_cube_distance)
        if self._at_table_ready(ARM_TUCKED, world.PICK_OR_PLACE_TABLES) and nearest < world.PICK_REACH_M:
            if p < self.faults.pickfail:
                self.failure_sum += self.faults.pickfail
            else:
                success = True
                self.held = self.robot_cube_distance.index(nearest)
                self.arm = ARM_PICK
        self.update_feedback()
        self.time += 12.0
        if self.pose in world.PICK_TABLES:
            self.visited[world.PICK_TABLES.index(self.pose)] = True
        return success

    def ready_to_place(self) -> bool:
        return self._at_table_ready(ARM_TUCKED, world.PICK_TABLES) or self._at_table_ready(
            ARM_PICK, (world.PLACE_TABLE,)
        )

    def place(self) -> bool:
        p = self.stream.random()
        success = False
        if self.ready_to_place() and self.held != NO_CUBE:
            if p < self.faults.placefail:
                self.failure_sum += self.faults.placefail
            else:
                success = True
                cube = self.held
                self.held = NO_CUBE
                self.arm = ARM_PLACE
                if self.pose == world.PLACE_TABLE:
                    self.cubes[cube] = list(world.CUBE_GOAL)
                else:
                    self.cubes[cube] = list(self.spawns[cube])
                self.spawn_aliased[cube] = False
        self.update_feedback()
        self.time += 5.0
        return success
