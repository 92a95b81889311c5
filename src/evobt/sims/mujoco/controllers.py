"""The robot's controllers, as generators over control periods (see :mod:`.world`).

Each yields after setting its commands and returns True or False from what the physics
and the sensors show at the end. Navigation acts only on the particle filter's
estimate; the pick finds the cube in the head camera's image; grasps hold by friction.
"""

from __future__ import annotations

import math

import numpy as np

from evobt.sims.mujoco.clock import CONTROL_DT, Controller
from evobt.sims.mujoco.faults import MoveFaults
from evobt.sims.mujoco.localisation import wrap
from evobt.sims.mujoco.planning import plan
from evobt.sims.mujoco.robot import (
    FINGER_CLOSED_M,
    GRASP_OFFSET_M,
    GRIP_FORCE_N,
    HEAD_DOWN_RAD,
    TUCKED,
    ArmPose,
)
from evobt.sims.mujoco.scene import CUBE_HALF_M, TABLE_TOP_M
from evobt.sims.mujoco.world import MujocoWorld
from evobt.tasks.pickplace import world as world_layout

SPEED = 0.3
TURN_RATE = 0.8
ARM_SPEED = 0.25
POSE_TOLERANCE_M = 0.05
YAW_TOLERANCE = 0.05
NEAR_POSE_M = 0.2
PICK_TURN_RAD = 0.7
"""More than the largest turn of the base a pick makes to face a cube: the head camera sees
0.56 rad either side, and a cube dropped off-centre at its table can lie near that edge."""
SLIP_GRIP_N = 0.25
SWEEP_SCANS = 16
SWEEP_SCAN_S = 0.5
LIFT_M = 0.1
CLEAR_REACH_M = 0.15
CLEAR_LIFT_M = 0.05
PLACE_SIDES_M = (0.0, 0.035, -0.035, 0.065, -0.065)
PLACE_FURTHER_M = (0.0, 0.035, 0.065)
GOAL_IN_VIEW_M = 0.25
PLACE_CLEARANCE_M = 0.065


def periods(seconds: float) -> range:
    return range(max(1, round(seconds / CONTROL_DT)))


def at_pose(
    world: MujocoWorld,
    target: tuple[float, float],
    yaw: float,
    distance: float = POSE_TOLERANCE_M,
    turn: float = YAW_TOLERANCE,
) -> bool:
    """Whether the *estimate* is within ``distance`` and ``turn`` of the target pose."""
    x, y, heading = world.filter.estimate()
    return math.hypot(target[0] - x, target[1] - y) < distance and abs(wrap(yaw - heading)) < turn


def near_pose(world: MujocoWorld, target: tuple[float, float], yaw: float) -> bool:
    """Whether a move to the target still counts as done: the estimate's drift and the
    turns of a pick allowed for."""
    return at_pose(world, target, yaw, NEAR_POSE_M, PICK_TURN_RAD)


def tucked(world: MujocoWorld, pose: ArmPose = TUCKED) -> bool:
    return world.robot.arm().near(pose)


def head_to(world: MujocoWorld, tilt: float) -> Controller:
    robot = world.robot
    robot.set_head(tilt)
    for _ in periods(3.0):
        yield
        if abs(robot.joint("head_tilt") - tilt) < 0.02:
            return True
    return False


def _arm_path(world: MujocoWorld, target: ArmPose) -> Controller:
    robot = world.robot
    start = robot.arm()
    distance = max(abs(target.lift - start.lift), abs(target.reach - start.reach))
    steps = periods(max(0.5, distance / ARM_SPEED))
    for k in steps:
        t = (k + 1) / len(steps)
        robot.set_arm(
            ArmPose(start.lift + (target.lift - start.lift) * t, start.reach + (target.reach - start.reach) * t)
        )
        yield
    for _ in periods(1.0):
        if tucked(world, target):
            return True
        yield
    return tucked(world, target)


def arm_to(world: MujocoWorld, target: ArmPose, name: str) -> Controller:
    """An arm configuration: the gripper opens first (so a held cube is let go); an extended hand
    rises a little, then the reach changes, then the lift, so the hand never sweeps through
    what lies on a table."""
    world.open_gripper()
    world.grasped = None
    world.arm_mode = None
    for _ in periods(0.3):
        yield
    start = world.robot.arm()
    if start.reach > CLEAR_REACH_M:
        yield from _arm_path(world, ArmPose(max(start.lift + CLEAR_LIFT_M, target.lift), start.reach))
    yield from _arm_path(world, ArmPose(world.robot.arm().lift, target.reach))
    reached = yield from _arm_path(world, target)
    world.arm_mode = name if reached else None
    return reached


def sweep_sigma(scan_index: int) -> float:
    """The likelihood's width at a sweep's ``scan_index``-th scan: wide (2.5 m) at first so
    the cloud can gather, narrowing to 0.15 m."""
    return max(0.15, 2.5 * 0.8**scan_index)


def localise(world: MujocoWorld, glare: bool) -> Controller:
    """Global localisation: turn a full circle, scanning, with a likelihood that narrows."""
    pf = world.filter
    pf.start_global()
    sweep = []
    for scan_index in range(SWEEP_SCANS):
        for _ in periods(SWEEP_SCAN_S):
            world.robot.drive(0.0, TURN_RATE)
            yield
        ranges = world.scan()
        if glare:
            blinded = world.rng.random(len(ranges)) < 0.9
            ranges[blinded] = world.rng.uniform(0.2, 8.0, int(blinded.sum()))
        pf.correct(ranges, sweep_sigma(scan_index))
        sweep.append((pf.turned, ranges))
    for _ in periods(0.3):
        yield
    return pf.settle(sweep)


def _ready_to_move(world: MujocoWorld) -> bool:
    head_up = world.robot.joint("head_tilt") < 0.2
    return head_up and (world.arm_tucked() or world.held_cube() is not None)


def navigate(world: MujocoWorld, target: tuple[float, float], yaw: float, faults: MoveFaults) -> Controller:
    """Plan on the map from the estimate, follow the path, then turn to ``yaw``.

    Already there, it succeeds whether or not ready, as the state machine's move does (a
    ``move_pick1`` right after a ``pick`` at that table, head still down); not ready, "there"
    includes the base turned by a pick to face a cube that lay off-centre. Otherwise it fails
    when not ready (head not up, arm neither tucked nor carrying), when no path exists,
    when the base makes no progress, when the filter loses track, or when a carried cube
    is lost.
    """
    robot, pf = world.robot, world.filter
    if at_pose(world, target, yaw):
        return True
    if not _ready_to_move(world):
        if at_pose(world, target, yaw, turn=PICK_TURN_RAD):
            return True
        yield
        return False
    x, y, _ = pf.estimate()
    path = plan((x, y), target)
    if path is None:
        yield
        return False
    length = sum(math.dist(a, b) for a, b in zip([(x, y), *path[:-1]], path, strict=True))
    if faults.drop and world.held_cube() is not None:
        world.open_gripper()
        for _ in periods(0.6):
            yield
        world.grasped = None
        return False
    deadline = world.time + 3.0 * length / SPEED + 20.0
    lost_pending = faults.lost
    carrying = world.held_cube() is not None
    travelled = 0.0
    for index, waypoint in enumerate(path):
        final = index == len(path) - 1
        best, best_time = math.inf, world.time
        while True:
            ex, ey, heading = pf.estimate()
            dx, dy = waypoint[0] - ex, waypoint[1] - ey
            distance = math.hypot(dx, dy)
            if distance < (0.03 if final else 0.2):
                break
            if pf.is_lost():
                pf.lose()
                return False
            if (carrying and world.held_cube() is None) or world.time > deadline:
                return False
            if distance < best - 0.05:
                best, best_time = distance, world.time
            elif world.time - best_time > 5.0:
                return False
            if lost_pending and travelled >= length / 2:
                lost_pending = False
                pf.shift(*world.rng.uniform(1.5, 2.5, 2))
            error = wrap(math.atan2(dy, dx) - heading)
            forward = SPEED * max(0.0, math.cos(error)) if abs(error) < 0.6 else 0.0
            if final:
                forward = min(forward, 0.8 * distance + 0.03)
            robot.drive(forward, float(np.clip(2.5 * error, -TURN_RATE, TURN_RATE)))
            yield
            travelled += forward * CONTROL_DT
    return (yield from _turn_to(world, yaw))


def _turn_to(world: MujocoWorld, yaw: float) -> Controller:
    for _ in periods(12.0):
        error = wrap(yaw - world.filter.estimate()[2])
        if abs(error) < YAW_TOLERANCE * 0.5:
            return True
        world.robot.drive(0.0, float(np.clip(2.5 * error, -TURN_RATE, TURN_RATE)))
        yield
    return False


def cube_in_view(world: MujocoWorld) -> int | None:
    """The nearest cube the head camera sees, within arm's length of the base."""
    x, y, _ = world.robot.pose()
    seen = []
    for cube in range(len(world.cubes)):
        position = world.cube_position(cube)
        distance = math.hypot(position[0] - x, position[1] - y)
        if distance < 1.0 and world.robot.sees(position, world.cube_geoms[cube]):
            seen.append((distance, cube))
    return min(seen)[1] if seen else None


def _into_frame(point: tuple[float, float], pose: tuple[float, float, float]) -> tuple[float, float]:
    """``point`` as (ahead, left) of a base standing at ``pose`` (x, y, yaw)."""
    x, y, yaw = pose
    dx, dy = point[0] - x, point[1] - y
    return dx * math.cos(yaw) + dy * math.sin(yaw), -dx * math.sin(yaw) + dy * math.cos(yaw)


def _out_of_frame(local: tuple[float, float], pose: tuple[float, float, float]) -> tuple[float, float]:
    """The world point that lies (ahead, left) of a base standing at ``pose``."""
    x, y, yaw = pose
    ahead, left = local
    return x + ahead * math.cos(yaw) - left * math.sin(yaw), y + ahead * math.sin(yaw) + left * math.cos(yaw)


def cube_in_base_frame(world: MujocoWorld, cube: int) -> tuple[float, float, float]:
    """The camera's measurement of the cube, in the base frame (a few millimetres of noise)."""
    position = world.cube_position(cube) + world.rng.normal(0.0, 0.003, 3)
    forward, side = _into_frame((position[0], position[1]), world.robot.pose())
    return forward, side, float(position[2])


def pick(world: MujocoWorld, slip: bool) -> Controller:
    """See the cube, face it, reach, close, lift; success only if the pads hold it up."""
    robot = world.robot
    if not tucked(world):
        yield
        return False
    for _ in periods(0.5):
        yield
    cube = cube_in_view(world)
    if cube is None:
        return False
    for _ in periods(3.0):
        forward, side, _ = cube_in_base_frame(world, cube)
        bearing = math.atan2(side, forward)
        if abs(bearing) < 0.01:
            break
        robot.drive(0.0, float(np.clip(3.0 * bearing, -0.5, 0.5)))
        yield
    forward, _, height = cube_in_base_frame(world, cube)
    reach = forward - GRASP_OFFSET_M
    if not 0.1 < reach < 0.58:
        return False
    world.open_gripper()
    grasp_height = height + 0.008
    yield from _arm_path(world, ArmPose(grasp_height, 0.0))
    yield from _arm_path(world, ArmPose(grasp_height, reach))
    if slip:
        robot.set_grip_force(SLIP_GRIP_N)
    robot.set_fingers(FINGER_CLOSED_M)
    for _ in periods(0.8):
        yield
    yield from _arm_path(world, ArmPose(grasp_height + LIFT_M, reach))
    for _ in periods(0.4):
        yield
    lifted = world.cube_position(cube)[2] > TABLE_TOP_M + CUBE_HALF_M + LIFT_M / 2
    held = lifted and world.pinched_cube() == cube
    robot.set_grip_force(GRIP_FORCE_N)
    if held:
        world.grasp(cube)
        world.arm_mode = "pick"
        return True
    world.open_gripper()
    yield from _arm_path(world, ArmPose(robot.arm().lift, 0.0))
    back = yield from _arm_path(world, TUCKED)
    world.arm_mode = "tuck" if back else None
    return False


def _surface_below(world: MujocoWorld, cube: int) -> float:
    """Free drop under the held cube to the static world (table or floor)."""
    position = world.cube_position(cube)
    hit = np.zeros(1, dtype=np.int32)
    distance = world.mj.mj_ray(
        world.model, world.data, position, np.array([0.0, 0.0, -1.0]), world.robot.ray_groups, 1, -1, hit, None
    )
    return distance - CUBE_HALF_M if distance >= 0 else math.inf


def _goal_as_seen(world: MujocoWorld, held: np.ndarray) -> tuple[float, float]:
    """Where to aim the held cube: the goal, as the robot believes it lies from its estimate,
    when that is right below the hand; anywhere else (a pick table), the hand's own spot."""
    gx, gy, _ = world_layout.CUBE_GOAL
    goal = _out_of_frame(_into_frame((gx, gy), world.filter.estimate()), world.robot.pose())
    return goal if math.dist(goal, held[:2]) < GOAL_IN_VIEW_M else (float(held[0]), float(held[1]))


def landing_spot(
    base: tuple[float, float], held: tuple[float, float], angle: float, further: float
) -> tuple[float, float]:
    """Where a held cube comes down after the base turns by ``angle`` and the arm reaches
    ``further``."""
    dx, dy = held[0] - base[0], held[1] - base[1]
    radius = math.hypot(dx, dy)
    scale = (radius + further) / radius
    c, s = math.cos(angle) * scale, math.sin(angle) * scale
    return base[0] + c * dx - s * dy, base[1] + s * dx + c * dy


def place_spot(
    base: tuple[float, float], held: tuple[float, float], others: list[tuple[float, float]], aim: tuple[float, float]
) -> tuple[float, float] | None:
    """Where to set a held cube down, as (turn of the base in radians, extra reach in metres):
    of the spots a small turn (sideways) and a longer reach (away) give, the one nearest
    ``aim`` that keeps clear of ``others``; None when every spot is taken."""
    radius = math.hypot(held[0] - base[0], held[1] - base[1])
    best: tuple[float, float, float] | None = None
    for further in PLACE_FURTHER_M:
        for side in PLACE_SIDES_M:
            angle = side / radius
            spot = landing_spot(base, held, angle, further)
            if all(math.dist(spot, other) > PLACE_CLEARANCE_M for other in others):
                miss = math.dist(spot, aim)
                if best is None or miss < best[0]:
                    best = (miss, angle, further)
    return None if best is None else (best[1], best[2])


def partly_seen(world: MujocoWorld, cube: int, centre: np.ndarray) -> bool:
    """Whether the head camera sees any of the top of ``cube`` (centred at ``centre``): the
    held cube hides the centre of a cube set down just beyond it, not the whole of it."""
    inset = 0.7 * CUBE_HALF_M
    points = [centre] + [centre + np.array([sx * inset, sy * inset, 0.9 * CUBE_HALF_M])
                         for sx in (-1, 1) for sy in (-1, 1)]
    return any(world.robot.sees(point, world.cube_geoms[cube]) for point in points)


def _make_room(world: MujocoWorld, cube: int) -> Controller:
    """Turn the base to the place spot chosen beside the cubes the camera sees there. Returns
    the extra reach."""
    robot = world.robot
    x, y, _ = robot.pose()
    held = world.cube_position(cube)
    others = []
    for k in range(len(world.cubes)):
        position = world.cube_position(k)
        if k != cube and partly_seen(world, k, position):
            others.append((float(position[0]), float(position[1])))
    spot = place_spot((x, y), (float(held[0]), float(held[1])), others, _goal_as_seen(world, held))
    if spot is None:
        return 0.0
    angle, further = spot
    start = robot.pose()[2]
    for _ in periods(3.0):
        error = wrap(start + angle - robot.pose()[2])
        if abs(error) < 0.005:
            break
        robot.drive(0.0, float(np.clip(3.0 * error, -0.4, 0.4)))
        yield
    return further


def place(world: MujocoWorld, jam: bool) -> Controller:
    """Lower the held cube onto the surface below, open, back away; fails if nothing is below."""
    robot = world.robot
    cube = world.held_cube()
    if cube is None or robot.joint("head_tilt") < HEAD_DOWN_RAD - 0.1:
        yield
        return False
    drop = _surface_below(world, cube)
    if drop > 0.3:
        yield
        return False
    further = yield from _make_room(world, cube)
    arm = robot.arm()
    if further:
        yield from _arm_path(world, ArmPose(arm.lift, arm.reach + further))
    yield from _arm_path(world, ArmPose(arm.lift - drop + 0.004, arm.reach + further))
    if not jam:
        world.open_gripper()
    for _ in periods(0.6):
        yield
    if world.pinched_cube() is not None:
        yield from _arm_path(world, arm)
        return False
    world.grasped = None
    world.arm_mode = "place"
    lowered = robot.arm()
    yield from _arm_path(world, ArmPose(lowered.lift + 0.06, lowered.reach))
    yield from _arm_path(world, ArmPose(lowered.lift + 0.06, 0.1))
    return world.held_cube() is None
