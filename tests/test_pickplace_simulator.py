"""The pick-and-place state machine: transitions, feedback, Dropping, behaviors, fitness.

Failure branches are forced with a stream whose draws are scripted: each test queues the
numbers the transition under test will draw, so every branch is reached on purpose.
Set-up steps run under the deterministic level and draw from a real stream.
"""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evobt.engine import Leaf, Status
from evobt.genome import read_tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.pickplace import world as geo
from evobt.tasks.pickplace.behaviors import VOCABULARY, make_behavior
from evobt.tasks.pickplace.episode import cube_layouts, play, score_episode
from evobt.tasks.pickplace.faults import FAULT_LEVELS, FaultLevel
from evobt.tasks.pickplace.fitness import episode_cost
from evobt.tasks.pickplace.simulator import (
    ARM_DOWN,
    ARM_PICK,
    ARM_PLACE,
    ARM_STRETCHED,
    ARM_TUCKED,
    ARM_UP,
    HEAD_DOWN,
    HEAD_UP,
    NO_CUBE,
    PickPlaceWorld,
)

DET = FAULT_LEVELS["deterministic"]
STOCH3 = FAULT_LEVELS["stoch3"]
SAFETY = FAULT_LEVELS["safety"]
S, F, R = Status.SUCCESS, Status.FAILURE, Status.RUNNING


class Stream:
    """Scripted draws first, then a real stream; counts every draw."""

    def __init__(self, seed: int = 1) -> None:
        self.queue: list[float] = []
        self.fallback = RandomStream.for_episode(seed, 0)
        self.draws = 0

    def script(self, *values: float) -> None:
        self.queue = list(values)
        self.draws = 0

    def random(self) -> float:
        self.draws += 1
        return self.queue.pop(0) if self.queue else self.fallback.random()

    def uniform(self, low: float, high: float) -> float:
        return low + (high - low) * self.random()


def new_world(layout: tuple[int, ...] = (0,)) -> tuple[PickPlaceWorld, Stream]:
    stream = Stream()
    return PickPlaceWorld(list(layout), DET, stream), stream


def ready_to_move(w: PickPlaceWorld) -> None:
    assert w.localise() and w.move_arm(ARM_TUCKED) and w.move_head(HEAD_UP)


def ready_to_pick(w: PickPlaceWorld, table: int = geo.PICK_TABLE_0) -> None:
    ready_to_move(w)
    assert w.move(table)
    w.move_head(HEAD_DOWN)


def holding(w: PickPlaceWorld) -> None:
    """Pick cube 0 at pick table 0 and raise the head: ready to carry it."""
    ready_to_pick(w)
    assert w.pick()
    w.move_head(HEAD_UP)


def goal_state(w: PickPlaceWorld) -> None:
    holding(w)
    assert w.move(geo.PLACE_TABLE)
    w.move_head(HEAD_DOWN)
    assert w.place()


def pose_xy(pose: int) -> tuple[float, float]:
    return geo.POSES[pose]


def estimate(w: PickPlaceWorld) -> tuple[float, float]:
    return (w.est_x, w.est_y)


def dist(a: tuple[float, float], b: tuple[float, float]) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


# ----- initial state -----


def test_initial_state_and_feedback_without_noise() -> None:
    w, stream = new_world()
    assert not w.localised and w.head == HEAD_DOWN and w.arm == ARM_STRETCHED
    assert w.pose == geo.SPAWN and (w.x, w.y) == (2.40, -11.0)
    assert w.held == NO_CUBE and w.visited == [False, False, False]
    assert w.time == 0.0 and w.failure_sum == 0.0
    assert estimate(w) == geo.INITIAL_ESTIMATE
    assert w.loc_error == pytest.approx(11.23, abs=0.01)
    assert w.goal_distance == pytest.approx([math.dist(geo.CUBE_SPAWNS[0], geo.CUBE_GOAL)])
    assert w.robot_cube_distance == pytest.approx([dist(geo.CUBE_SPAWNS[0][:2], (2.40, -11.0))])
    assert stream.draws == 0
    assert not w.task_done()


def test_scenario_layouts() -> None:
    assert cube_layouts(1) == [[0]]
    assert cube_layouts(2) == [[0], [1], [2]]
    assert cube_layouts(3) == [[0, 1, 2]]
    with pytest.raises(ValueError):
        cube_layouts(4)


def test_a_layout_puts_its_cubes_at_their_spawns() -> None:
    w, _ = new_world((2,))
    assert w.cubes == [list(geo.CUBE_SPAWNS[2])]
    w3, _ = new_world((0, 1, 2))
    assert w3.cubes == [list(pose) for pose in geo.CUBE_SPAWNS]


# ----- localise -----


def test_localise_success() -> None:
    w, stream = new_world()
    w.faults = STOCH3
    stream.script(0.5, 0.3, 0.7)
    assert w.localise()
    assert w.localised
    assert estimate(w) == pytest.approx((2.40 + 0.03, -11.0 + 0.07))
    assert w.loc_error == pytest.approx(math.hypot(0.03, 0.07))
    assert w.time == 7.0 and w.failure_sum == 0.0
    assert stream.draws == 3


def test_localise_failure_grows_the_error_and_the_failure_sum() -> None:
    w, stream = new_world()
    w.faults = STOCH3
    before = estimate(w)
    stream.script(0.1, 0.25, 0.75)
    assert not w.localise()
    assert not w.localised
    assert w.failure_sum == pytest.approx(0.2)
    assert estimate(w) == pytest.approx((before[0] + 1.75, before[1] + 2.25))
    assert w.loc_error == pytest.approx(dist(estimate(w), (w.x, w.y)))
    assert w.time == 7.0


def test_a_failed_localise_loses_an_existing_localisation() -> None:
    w, stream = new_world()
    assert w.localise()
    w.faults = STOCH3
    stream.script(0.0)
    assert not w.localise()
    assert not w.localised


def test_deterministic_draws_p_but_never_fails() -> None:
    w, stream = new_world()
    stream.script(0.0, 0.5, 0.5)
    assert w.localise()
    assert stream.draws == 3 and w.failure_sum == 0.0


# ----- head -----


@pytest.mark.parametrize("head", [HEAD_UP, HEAD_DOWN])
def test_head_moves_draw_nothing_and_leave_the_feedback(head: int) -> None:
    w, stream = new_world()
    assert w.localise()
    feedback = (estimate(w), w.loc_error, list(w.robot_cube_distance))
    stream.script()
    assert w.move_head(head)
    assert w.head == head
    assert w.time == 7.0 + 2.0
    assert stream.draws == 0
    assert (estimate(w), w.loc_error, list(w.robot_cube_distance)) == feedback


# ----- feedback -----


@pytest.mark.parametrize(
    ("pose", "heading"),
    [
        (geo.SPAWN, (0, 1)),
        (geo.PICK_TABLE_0, (0, -1)),
        (geo.PICK_TABLE_1, (0, -1)),
        (geo.PICK_TABLE_2, (-1, 0)),
        (geo.PLACE_TABLE, (1, 0)),
        (geo.random_pose(3), (1, 0)),
        (geo.ORIGIN, (1, 0)),
        (geo.ELSEWHERE, (1, 0)),
    ],
)
def test_heading_of_each_pose(pose: int, heading: tuple[int, int]) -> None:
    assert geo.heading(pose) == heading


def test_a_held_cube_follows_the_robot() -> None:
    w, stream = new_world()
    holding(w)
    stream.script(0.5, 0.5, 0.75, 0.25, 0.5)
    w.update_feedback()
    x, y = pose_xy(geo.PICK_TABLE_0)
    assert w.cubes[0] == pytest.approx([x + 0.05, y - 0.3 - 0.05, 1.35])
    assert w.goal_distance[0] == pytest.approx(math.dist(w.cubes[0], geo.CUBE_GOAL))
    assert w.robot_cube_distance[0] == pytest.approx(dist((x, y), (w.cubes[0][0], w.cubes[0][1])))
    assert stream.draws == 5


def test_localised_feedback_puts_the_estimate_near_the_true_pose() -> None:
    w, stream = new_world()
    assert w.localise()
    stream.script(1.0, 0.0)
    w.update_feedback()
    assert estimate(w) == pytest.approx((2.40 + 0.1, -11.0))


# ----- arm -----


@pytest.mark.parametrize("configuration", [ARM_TUCKED, ARM_STRETCHED, ARM_UP, ARM_DOWN])
def test_arm_moves_always_succeed_and_update_the_feedback(configuration: int) -> None:
    w, stream = new_world()
    before = estimate(w)
    stream.script(0.0, 0.0)
    assert w.move_arm(configuration)
    assert w.arm == configuration
    assert w.time == 3.0
    assert estimate(w) == pytest.approx((before[0] + 1.5, before[1] + 1.5))
    assert stream.draws == 2


def test_arm_move_drops_a_held_cube_where_it_was_last_seen() -> None:
    w, stream = new_world()
    holding(w)
    last_seen = list(w.cubes[0])
    stream.script()
    assert w.move_arm(ARM_TUCKED)
    assert w.held == NO_CUBE
    assert w.cubes[0] == last_seen
    assert 1.3 <= w.cubes[0][2] <= 1.4
    assert stream.draws == 2  # estimate only: nothing is held during the update


def test_after_an_arm_drop_carrying_the_cube_moves_its_spawn_too() -> None:
    w, _ = new_world()
    holding(w)
    first_seen = list(w.cubes[0])
    w.move_arm(ARM_TUCKED)
    w.move_head(HEAD_DOWN)
    assert w.pick()
    again = list(w.cubes[0])
    assert again != first_seen
    assert w.spawns[0] == again
    assert w.move_arm(ARM_TUCKED)
    assert w.cubes[0] == again


# ----- move -----


def test_already_at_target_succeeds_without_moving_but_adds_time_and_feedback() -> None:
    w, stream = new_world()
    start = estimate(w)
    stream.script(0.5, 0.0, 1.0)
    assert w.move(geo.SPAWN)  # not localised, head down: not ready, but already there
    assert w.pose == geo.SPAWN and (w.x, w.y) == pose_xy(geo.SPAWN)
    assert w.time == pytest.approx(dist(pose_xy(geo.SPAWN), start) / 0.3)
    assert estimate(w) == pytest.approx((start[0] + 1.5, start[1] + 2.5))
    assert stream.draws == 3


def test_already_at_target_on_a_safe_move_adds_the_detour() -> None:
    w, _ = new_world()
    start = estimate(w)
    assert w.move(geo.SPAWN, safe=True)
    assert w.time == pytest.approx((dist(pose_xy(geo.SPAWN), start) + 15.0) / 0.3)


@pytest.mark.parametrize(
    "unready",
    [
        lambda w: setattr(w, "localised", False),
        lambda w: setattr(w, "head", HEAD_DOWN),
        lambda w: setattr(w, "arm", ARM_STRETCHED),
        lambda w: setattr(w, "arm", ARM_PLACE),
    ],
    ids=["not-localised", "head-down", "arm-stretched", "arm-place"],
)
@pytest.mark.parametrize("safe", [False, True])
def test_move_fails_without_moving_when_not_ready(unready, safe: bool) -> None:
    w, stream = new_world()
    ready_to_move(w)
    unready(w)
    start, time = estimate(w), w.time
    stream.script(0.9)
    assert not w.move(geo.PICK_TABLE_0, safe=safe)
    assert w.pose == geo.SPAWN and (w.x, w.y) == pose_xy(geo.SPAWN)
    detour = 15.0 if safe else 0.0
    assert w.time - time == pytest.approx((dist(pose_xy(geo.SPAWN), start) + detour) / 0.3)
    assert w.failure_sum == 0.0
    assert stream.draws == 3


def carrying_world(estimate_at: tuple[float, float] = (0.0, -4.0)) -> tuple[PickPlaceWorld, Stream]:
    """Holding cube 0 at pick table 0 under stoch3, with a hand-set estimate that is far
    from the true pose, so that rules using the estimate and the true pose differ."""
    w, stream = new_world()
    holding(w)
    w.faults = STOCH3
    w.est_x, w.est_y = estimate_at
    return w, stream


def half_way(target: int, start: tuple[float, float]) -> tuple[float, float]:
    tx, ty = pose_xy(target)
    return ((tx + start[0]) / 2, (ty + start[1]) / 2)


def test_move_case_1_drops_the_cube_and_loses_localisation_half_way() -> None:
    w, stream = carrying_world()
    last_seen, start, time = list(w.cubes[0]), estimate(w), w.time
    stream.script(0.004, 0.2, 0.4, 0.5, 0.5)  # p < d*l = 0.005
    assert not w.move(geo.PLACE_TABLE)
    half = half_way(geo.PLACE_TABLE, start)
    assert w.pose == geo.ELSEWHERE and (w.x, w.y) == pytest.approx(half)
    assert not w.localised
    assert w.held == NO_CUBE and w.cubes[0] == last_seen
    assert w.failure_sum == pytest.approx(0.05 * 0.1)
    # estimate at the half-way pose, then the unlocalised feedback lets it grow
    assert estimate(w) == pytest.approx((half[0] + 0.02 + 2.0, half[1] + 0.04 + 2.0))
    assert w.time - time == pytest.approx(dist(half, start) / 0.3)
    assert stream.draws == 5


def test_move_case_2_drops_the_cube_and_keeps_localisation() -> None:
    w, stream = carrying_world()
    last_seen, start = list(w.cubes[0]), estimate(w)
    stream.script(0.03, 0.2, 0.4)  # d*l <= p, p - d*l < (1-l)*d = 0.045
    assert not w.move(geo.PLACE_TABLE)
    half = half_way(geo.PLACE_TABLE, start)
    assert (w.x, w.y) == pytest.approx(half) and w.pose == geo.ELSEWHERE
    assert w.localised
    assert w.held == NO_CUBE and w.cubes[0] == last_seen
    assert w.failure_sum == pytest.approx(0.9 * 0.05)
    # the estimate is only set by the feedback update: p and two draws in all
    assert estimate(w) == pytest.approx((half[0] + 0.02, half[1] + 0.04))
    assert stream.draws == 3


def test_move_case_3_loses_localisation_and_keeps_the_cube() -> None:
    w, stream = carrying_world()
    start = estimate(w)
    stream.script(0.1, 0.2, 0.4, 0.5, 0.5)  # p - d < l*(1-d) = 0.095
    assert not w.move(geo.PLACE_TABLE)
    half = half_way(geo.PLACE_TABLE, start)
    assert (w.x, w.y) == pytest.approx(half) and w.pose == geo.ELSEWHERE
    assert not w.localised and w.held == 0
    assert w.failure_sum == pytest.approx(0.1 * 0.95)
    assert estimate(w) == pytest.approx((half[0] + 0.02 + 2.0, half[1] + 0.04 + 2.0))
    assert stream.draws == 8  # p, estimate x y, feedback estimate x y, cube x y z


def test_move_case_3_without_a_cube_uses_the_plain_lost_probability() -> None:
    w, stream = new_world()
    ready_to_move(w)
    w.faults = STOCH3
    stream.script(0.09)
    assert not w.move(geo.PICK_TABLE_0)
    assert not w.localised and w.pose == geo.ELSEWHERE
    assert w.failure_sum == pytest.approx(0.1)


def test_move_case_4_reaches_the_target() -> None:
    w, stream = carrying_world()
    start, time = estimate(w), w.time
    stream.script(0.5, 0.2, 0.4, 0.5, 0.5, 0.5, 0.5, 0.5)
    assert w.move(geo.PLACE_TABLE)
    target = pose_xy(geo.PLACE_TABLE)
    assert w.pose == geo.PLACE_TABLE and (w.x, w.y) == target
    assert w.localised and w.held == 0 and w.failure_sum == 0.0
    assert estimate(w) == pytest.approx((target[0] + 0.05, target[1] + 0.05))
    assert w.time - time == pytest.approx(dist(target, start) / 0.3)
    assert w.cubes[0] == pytest.approx([target[0] + 0.3, target[1], 1.35])
    assert stream.draws == 8


# (move succeeded, still localised, still holding) per branch of a move
BRANCH_OUTCOMES = {1: (False, False, False), 2: (False, True, False), 3: (False, False, True), 4: (True, True, True)}


@pytest.mark.parametrize(
    ("p", "case"), [(0.004, 1), (0.006, 2), (0.049, 2), (0.051, 3), (0.144, 3), (0.146, 4), (0.99, 4)]
)
def test_the_four_branches_split_p_in_order(p: float, case: int) -> None:
    w, stream = carrying_world()
    stream.script(p)
    success = w.move(geo.PLACE_TABLE)
    assert (success, w.localised, w.held == 0) == BRANCH_OUTCOMES[case]


def test_safe_move_never_fails_once_ready_and_takes_the_detour() -> None:
    w, stream = carrying_world()
    w.faults = SAFETY
    start, time = estimate(w), w.time
    stream.script(0.0)
    assert w.move(geo.PLACE_TABLE, safe=True)
    assert w.pose == geo.PLACE_TABLE and w.held == 0 and w.localised
    assert w.failure_sum == 0.0
    assert w.time - time == pytest.approx((dist(pose_xy(geo.PLACE_TABLE), start) + 15.0) / 0.3)
    assert stream.draws == 8  # p is drawn even though it is not used


def test_deterministic_moves_never_fail() -> None:
    w, stream = carrying_world()
    w.faults = DET
    stream.script(0.0)
    assert w.move(geo.PLACE_TABLE)
    assert w.held == 0 and w.localised


def test_safety_level_is_stoch3_with_riskier_moves() -> None:
    assert (SAFETY.locfail, SAFETY.pickfail, SAFETY.placefail) == (STOCH3.locfail, STOCH3.pickfail, STOCH3.placefail)
    assert (SAFETY.drop, SAFETY.lost) == (0.2, 0.4)
    assert all(getattr(DET, name) == 0.0 for name in ("locfail", "pickfail", "placefail", "drop", "lost"))


# ----- pick -----


def test_pick_success() -> None:
    w, stream = new_world()
    ready_to_pick(w)
    w.faults = STOCH3
    time = w.time
    stream.script(0.5)
    assert w.pick()
    assert w.held == 0 and w.arm == ARM_PICK
    assert w.time - time == 12.0
    assert w.visited == [True, False, False]
    assert 1.3 <= w.cubes[0][2] <= 1.4
    assert stream.draws == 1 + 2 + 3


@pytest.mark.parametrize(
    "spoil",
    [
        lambda w: setattr(w, "localised", False),
        lambda w: setattr(w, "head", HEAD_UP),
        lambda w: setattr(w, "arm", ARM_STRETCHED),
    ],
    ids=["not-localised", "head-up", "arm-not-tucked"],
)
def test_pick_fails_without_its_preconditions_but_marks_the_table(spoil) -> None:
    w, _ = new_world()
    ready_to_pick(w)
    spoil(w)
    time = w.time
    assert not w.pick()
    assert w.held == NO_CUBE
    assert w.time - time == 12.0
    assert w.failure_sum == 0.0
    assert w.visited == [True, False, False]


def test_pick_needs_a_table() -> None:
    w, _ = new_world()
    ready_to_move(w)
    w.move_head(HEAD_DOWN)
    w.robot_cube_distance[0] = 0.1
    assert not w.pick()
    assert w.visited == [False, False, False]


def test_pick_needs_a_cube_within_reach() -> None:
    w, _ = new_world()
    ready_to_pick(w, geo.PICK_TABLE_1)
    assert min(w.robot_cube_distance) > 0.8
    assert not w.pick()
    assert w.visited == [False, True, False]


def test_pick_reads_the_distance_of_the_last_feedback_update() -> None:
    w, _ = new_world()
    ready_to_pick(w)
    w.robot_cube_distance[0] = 0.81
    assert not w.pick()
    w.robot_cube_distance[0] = 0.79
    assert w.pick()


def test_pick_failure_adds_its_probability() -> None:
    w, stream = new_world()
    ready_to_pick(w)
    w.faults = STOCH3
    stream.script(0.1)
    assert not w.pick()
    assert w.held == NO_CUBE and w.arm == ARM_TUCKED
    assert w.failure_sum == pytest.approx(0.2)
    assert w.visited[0]


def test_pick_takes_the_nearest_cube() -> None:
    w, _ = new_world((0, 1, 2))
    ready_to_pick(w, geo.PICK_TABLE_1)
    assert w.pick()
    assert w.held == 1
    assert w.visited == [False, True, False]


def test_a_cube_at_the_goal_can_be_picked_again_at_the_place_table() -> None:
    w, _ = new_world()
    goal_state(w)
    assert w.task_done()
    w.move_arm(ARM_TUCKED)
    assert w.pick()
    assert w.held == 0 and not w.task_done()
    assert w.visited == [True, False, False]


# ----- place -----


def test_place_at_the_place_table_puts_the_cube_at_the_goal() -> None:
    w, stream = new_world()
    holding(w)
    assert w.move(geo.PLACE_TABLE)
    w.move_head(HEAD_DOWN)
    w.faults = STOCH3
    time = w.time
    stream.script(0.5)
    assert w.place()
    assert w.cubes[0] == list(geo.CUBE_GOAL)
    assert w.goal_distance == [0.0] and w.task_done() and w.cube_at_goal(0)
    assert w.held == NO_CUBE and w.arm == ARM_PLACE
    assert w.time - time == 5.0
    assert stream.draws == 1 + 2


def test_place_failure_keeps_the_cube() -> None:
    w, stream = new_world()
    holding(w)
    assert w.move(geo.PLACE_TABLE)
    w.move_head(HEAD_DOWN)
    w.faults = STOCH3
    stream.script(0.05)
    assert not w.place()
    assert w.held == 0 and w.arm == ARM_PICK
    assert w.failure_sum == pytest.approx(0.1)


def test_place_needs_a_held_cube() -> None:
    w, _ = new_world()
    ready_to_pick(w)
    w.arm = ARM_PICK
    time = w.time
    assert not w.place()
    assert w.time - time == 5.0 and w.failure_sum == 0.0


@pytest.mark.parametrize(
    "spoil",
    [lambda w: setattr(w, "localised", False), lambda w: setattr(w, "head", HEAD_UP)],
    ids=["not-localised", "head-up"],
)
def test_place_needs_localisation_and_the_head_down(spoil) -> None:
    w, _ = new_world()
    holding(w)
    assert w.move(geo.PLACE_TABLE)
    w.move_head(HEAD_DOWN)
    spoil(w)
    assert not w.place()
    assert w.held == 0


def test_place_at_a_pick_table_needs_the_arm_tucked() -> None:
    w, _ = new_world()
    holding(w)
    w.move_head(HEAD_DOWN)
    assert not w.place()  # arm Pick at a pick table
    w.arm = ARM_TUCKED  # unreachable in play (an arm move drops the cube), so set by hand
    assert w.place()
    assert w.cubes[0] == w.spawns[0] and w.cubes[0] is not w.spawns[0]
    assert w.held == NO_CUBE and w.arm == ARM_PLACE


# ----- Dropping -----


def test_a_cube_dropped_while_moving_stays_where_it_was_last_held() -> None:
    w, stream = carrying_world()
    last_seen = list(w.cubes[0])
    stream.script(0.03)
    w.move(geo.PLACE_TABLE)
    assert w.held == NO_CUBE
    assert w.cubes[0] == last_seen
    assert dist(pose_xy(geo.PICK_TABLE_0), (last_seen[0], last_seen[1])) < 0.5
    assert 1.3 <= last_seen[2] <= 1.4


def test_after_a_move_drop_a_second_drop_returns_the_cube_to_the_first_drop_point() -> None:
    w, stream = carrying_world()
    first_drop = list(w.cubes[0])
    stream.script(0.03)
    w.move(geo.PLACE_TABLE)
    w.faults = DET
    assert w.move(geo.PICK_TABLE_0)
    w.move_arm(ARM_TUCKED)
    w.move_head(HEAD_DOWN)
    assert w.pick()
    carried = list(w.cubes[0])
    assert carried != first_drop
    assert w.spawns[0] == first_drop  # the copy made by the move-drop no longer follows the cube
    w.move_arm(ARM_TUCKED)
    assert w.held == NO_CUBE
    assert w.cubes[0] == first_drop


def test_after_an_arm_drop_a_move_drop_leaves_the_cube_where_it_was_last_held() -> None:
    w, stream = new_world()
    holding(w)
    first = list(w.cubes[0])
    w.move_arm(ARM_TUCKED)
    w.move_head(HEAD_DOWN)
    assert w.pick()
    carried = list(w.cubes[0])
    assert carried != first
    w.move_head(HEAD_UP)
    w.faults = STOCH3
    stream.script(0.03)
    w.move(geo.PLACE_TABLE)
    assert w.held == NO_CUBE
    assert w.cubes[0] == carried


# ----- behaviors -----


def leaf_for(token: str, w: PickPlaceWorld) -> Leaf:
    return Leaf(make_behavior(token, w))


def test_every_vocabulary_token_has_a_behavior() -> None:
    w, _ = new_world()
    for token in VOCABULARY.leaves:
        status = leaf_for(token, w).tick()
        expected = (S, F) if VOCABULARY.is_condition(token) else (R,)
        assert status in expected, token
    with pytest.raises(KeyError):
        make_behavior("fly", w)


def test_an_action_starts_on_one_tick_and_acts_on_the_next() -> None:
    w, stream = new_world()
    node = leaf_for("localise", w)
    assert node.tick() == R
    assert not w.localised and w.time == 0.0 and stream.draws == 0
    assert node.tick() == S
    assert w.localised and w.time == 7.0


def test_an_action_whose_goal_holds_repeats_its_result_without_acting() -> None:
    w, _ = new_world()
    node = leaf_for("localise", w)
    node.tick()
    node.tick()
    for _ in range(3):
        assert node.tick() == S
    assert w.time == 7.0


def run_action(node: Leaf) -> Status:
    assert node.tick() == R
    return node.tick()


def test_localise_resets_when_the_robot_is_not_localised() -> None:
    w, _ = new_world()
    node = leaf_for("localise", w)
    assert run_action(node) == S
    w.localised = False
    assert node.tick() == R


def test_localise_failure_is_retried() -> None:
    w, stream = new_world()
    w.faults = STOCH3
    node = leaf_for("localise", w)
    node.tick()
    stream.script(0.0)
    assert node.tick() == F
    assert node.tick() == R


@pytest.mark.parametrize(
    ("token", "configuration"),
    [("tuck", ARM_TUCKED), ("stretch", ARM_STRETCHED), ("all_up", ARM_UP), ("all_down", ARM_DOWN)],
)
def test_arm_actions_reset_when_the_arm_is_elsewhere(token: str, configuration: int) -> None:
    w, _ = new_world()
    node = leaf_for(token, w)
    assert run_action(node) == S
    assert w.arm == configuration
    assert node.tick() == S
    w.arm = ARM_PLACE
    assert node.tick() == R


def test_pick_resets_while_no_cube_is_held() -> None:
    w, _ = new_world()
    node = leaf_for("pick", w)
    assert run_action(node) == F  # at spawn
    assert node.tick() == R  # retried at once: nothing is held


def test_pick_repeats_its_success_while_holding() -> None:
    w, _ = new_world()
    ready_to_pick(w)
    node = leaf_for("pick", w)
    assert run_action(node) == S
    time = w.time
    assert node.tick() == S and w.time == time


def test_place_resets_only_while_a_cube_is_held() -> None:
    w, _ = new_world()
    node = leaf_for("place", w)
    assert run_action(node) == F
    time = w.time
    assert node.tick() == F and w.time == time  # sticky: nothing held, so no reset
    ready_to_pick(w)
    assert w.pick()
    assert node.tick() == R


def test_move_resets_when_the_robot_is_not_at_its_target() -> None:
    w, _ = new_world()
    node = leaf_for("move_pick0", w)
    assert run_action(node) == F  # not ready
    assert node.tick() == R
    ready_to_move(w)
    assert node.tick() == S
    assert w.pose == geo.PICK_TABLE_0
    assert node.tick() == S
    w.pose = geo.ELSEWHERE
    assert node.tick() == R


@pytest.mark.parametrize(
    ("token", "target", "safe"),
    [
        ("move_pick0", geo.PICK_TABLE_0, False),
        ("move_pick1", geo.PICK_TABLE_1, False),
        ("move_pick2", geo.PICK_TABLE_2, False),
        ("move_place", geo.PLACE_TABLE, False),
        ("move_pick_s", geo.PICK_TABLE_0, True),
        ("move_place_s", geo.PLACE_TABLE, True),
        ("move_rand_1", geo.random_pose(1), False),
        ("move_rand_9", geo.random_pose(9), False),
        ("move_spawn", geo.SPAWN, False),
        ("move_origin", geo.ORIGIN, False),
    ],
)
def test_move_actions_go_to_their_pose(token: str, target: int, safe: bool) -> None:
    w, _ = new_world()
    ready_to_move(w)
    start, time = estimate(w), w.time
    assert run_action(leaf_for(token, w)) == S
    assert w.pose == target and (w.x, w.y) == pose_xy(target)
    assert w.time - time == pytest.approx((dist(pose_xy(target), start) + (15.0 if safe else 0.0)) / 0.3)


def test_distractor_poses() -> None:
    expected = [(-2, -9), (-4, -9), (2, 7), (-4, 0), (-3, -5), (3, -10), (-4, -12), (-3, -2), (4, 1)]
    assert [pose_xy(geo.random_pose(k)) for k in range(1, 10)] == expected
    assert pose_xy(geo.ORIGIN) == (0.0, 0.0)


@pytest.mark.parametrize(("token", "flag"), [("up", "manipulating"), ("down", "moving")])
def test_head_actions_reset_only_while_the_other_flag_is_down(token: str, flag: str) -> None:
    w, _ = new_world()
    if token == "down":
        w.head = HEAD_UP
    node = leaf_for(token, w)
    assert run_action(node) == S
    target = w.head
    w.head = HEAD_DOWN if target == HEAD_UP else HEAD_UP
    setattr(w, flag, True)
    assert node.tick() == S and w.head != target  # no reset: repeats without acting
    setattr(w, flag, False)
    assert node.tick() == R


def test_up_does_not_reset_while_its_head_is_up() -> None:
    w, _ = new_world()
    node = leaf_for("up", w)
    assert run_action(node) == S
    assert node.tick() == S


@pytest.mark.parametrize(
    ("token", "flag"),
    [
        ("tuck", "manipulating"),
        ("stretch", "manipulating"),
        ("pick", "manipulating"),
        ("place", "manipulating"),
        ("move_pick0", "moving"),
        ("move_place_s", "moving"),
    ],
)
def test_arm_pick_place_and_move_actions_raise_their_flag_while_running(token: str, flag: str) -> None:
    w, _ = new_world()
    node = leaf_for(token, w)
    assert node.tick() == R
    assert getattr(w, flag)
    other = "moving" if flag == "manipulating" else "manipulating"
    assert not getattr(w, other)
    node.tick()
    assert not getattr(w, flag)


@pytest.mark.parametrize("token", ["localise", "up", "down"])
def test_localise_and_head_actions_raise_no_flag(token: str) -> None:
    w, _ = new_world()
    assert leaf_for(token, w).tick() == R
    assert not w.manipulating and not w.moving


def test_a_halted_action_keeps_its_memory() -> None:
    w, _ = new_world()
    node = leaf_for("up", w)
    assert node.tick() == R
    node.halt()
    w.manipulating = True  # the reset rule does not hold, so the memory (RUNNING) survives
    assert node.tick() == S
    assert w.head == HEAD_UP


def test_a_halted_action_restarts_when_its_reset_rule_holds() -> None:
    w, _ = new_world()
    node = leaf_for("localise", w)
    assert node.tick() == R
    node.halt()
    assert node.tick() == R
    assert not w.localised


def condition(token: str, w: PickPlaceWorld) -> bool:
    return leaf_for(token, w).tick() == S


def test_holding_conditions() -> None:
    w, _ = new_world()
    assert not condition("have_block?", w) and condition("not_have_block?", w)
    holding(w)
    assert condition("have_block?", w) and not condition("not_have_block?", w)


def test_localised_and_tucked_conditions() -> None:
    w, _ = new_world()
    assert not condition("localised?", w) and not condition("tucked?", w)
    ready_to_move(w)
    assert condition("localised?", w) and condition("tucked?", w)


def test_visited_conditions_follow_pick_attempts() -> None:
    w, _ = new_world()
    ready_to_pick(w, geo.PICK_TABLE_2)
    assert not condition("table2_visited?", w)
    w.pick()
    assert condition("table2_visited?", w)
    assert not condition("table0_visited?", w) and not condition("table1_visited?", w)


def test_placed_and_done_conditions() -> None:
    w, _ = new_world()
    assert not condition("cube0_placed?", w) and not condition("task_done?", w)
    goal_state(w)
    assert condition("cube0_placed?", w) and condition("task_done?", w)
    assert not condition("cube1_placed?", w)  # no such cube in scenario 1
    w.move_arm(ARM_TUCKED)
    assert w.pick()
    assert not condition("cube0_placed?", w)


def test_placed_needs_no_cube_in_hand() -> None:
    w, _ = new_world((0, 1, 2))
    w.cubes[0] = list(geo.CUBE_GOAL)
    assert condition("cube0_placed?", w)
    w.held = 1
    assert not condition("cube0_placed?", w)


def test_task_done_needs_every_cube_at_the_goal() -> None:
    w, _ = new_world((0, 1, 2))
    w.goal_distance[:] = [0.0, 0.0, 1e-12]
    assert not condition("task_done?", w)
    w.goal_distance[2] = 0.0
    assert condition("task_done?", w)


def test_in_scenario_2_cube0_is_the_single_cube_wherever_it_spawns() -> None:
    w, _ = new_world((2,))
    w.cubes[0] = list(geo.CUBE_GOAL)
    assert condition("cube0_placed?", w)


# ----- fitness -----


def finished_world(layout: tuple[int, ...] = (0, 1, 2)) -> PickPlaceWorld:
    """A world whose every cost term is zero, so each test sets just the term it checks."""
    w, _ = new_world(layout)
    w.goal_distance[:] = [0.0] * len(layout)
    w.robot_cube_distance[:] = [0.0] * len(layout)
    w.loc_error = 0.0
    return w


def test_a_finished_world_costs_only_its_length() -> None:
    assert episode_cost(finished_world(), 14, 0.0) == 7.0


@pytest.mark.parametrize(
    ("field", "value", "cost"),
    [
        ("loc_error", 3.0, 1.0 * 9.0),
        ("time", 123.0, 0.1 * 123.0),
        ("failure_sum", 0.4, 150.0 * 0.4),
    ],
)
def test_each_scalar_cost_term(field: str, value: float, cost: float) -> None:
    w = finished_world()
    setattr(w, field, value)
    assert episode_cost(w, 0, 150.0) == pytest.approx(cost)


def test_robot_cube_term_squares_the_sum_over_cubes() -> None:
    w = finished_world()
    w.robot_cube_distance[:] = [0.5, 1.0, 1.5]
    assert episode_cost(w, 0, 0.0) == pytest.approx(2.0 * 3.0**2)


def test_cube_goal_term_squares_the_sum_and_marks_the_task_not_completed() -> None:
    w = finished_world()
    w.goal_distance[:] = [0.0, 1.0, 2.0]
    # 10 * 3^2, +300 not completed, -100 for the one cube at the goal
    assert episode_cost(w, 0, 0.0) == pytest.approx(90.0 + 300.0 - 100.0)


def test_not_completed_bonus_for_a_held_cube() -> None:
    w = finished_world((0,))
    w.goal_distance[0] = 1.0
    w.held = 0
    assert episode_cost(w, 0, 0.0) == pytest.approx(10.0 + 300.0 - 50.0)


def test_completed_task_gets_no_bonus_or_penalty() -> None:
    w = finished_world((0,))
    w.held = 0
    assert episode_cost(w, 4, 0.0) == 2.0


def test_delta_weighs_the_failure_sum() -> None:
    w = finished_world()
    w.failure_sum = 0.3
    assert episode_cost(w, 0, 0.0) == 0.0
    assert episode_cost(w, 0, 150.0) == pytest.approx(45.0)


def test_all_terms_add_up() -> None:
    w = finished_world()
    w.goal_distance[:] = [0.0, 1.0, 2.0]
    w.robot_cube_distance[:] = [0.5, 0.25, 0.25]
    w.loc_error, w.time, w.failure_sum = 3.0, 100.0, 0.4
    w.held = 2
    expected = 0.5 * 10 + 10 * 9 + 9 + 2 * 1 + 10 + 150 * 0.4 + 300 - 100 - 50
    assert episode_cost(w, 10, 150.0) == pytest.approx(expected)


def test_untouched_world_is_scored_on_its_initial_feedback() -> None:
    w, _ = new_world()
    goal = math.dist(geo.CUBE_SPAWNS[0], geo.CUBE_GOAL)
    robot_cube = dist(geo.CUBE_SPAWNS[0][:2], (2.40, -11.0))
    expected = 0.5 + 10 * goal**2 + w.loc_error**2 + 2 * robot_cube**2 + 300
    assert episode_cost(w, 1, 0.0) == pytest.approx(expected)


# ----- episodes and scenario 2 -----

FIG1 = read_tree(
    "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )", VOCABULARY
)


def test_scenario_2_averages_the_three_layouts_played_in_turn_on_one_stream() -> None:
    tree = read_tree("f( task_done? s( localise up tuck move_pick1 down pick move_place place ) )", VOCABULARY)
    outcome = score_episode(tree, 2, STOCH3, 150.0, RandomStream.for_episode(7, 3))
    stream = RandomStream.for_episode(7, 3)
    costs = []
    for layout in ([0], [1], [2]):
        w, _ = play(tree, layout, STOCH3, stream)
        costs.append(episode_cost(w, 11, 150.0))
    assert outcome.fitness == pytest.approx(-sum(costs) / 3)
    assert len(set(costs)) == 3


def test_scenario_2_is_completed_only_when_every_layout_is() -> None:
    stream = RandomStream.for_episode(0, 0)
    assert score_episode(FIG1, 1, DET, 0.0, stream).completed
    assert not score_episode(FIG1, 2, DET, 0.0, RandomStream.for_episode(0, 0)).completed


def test_scenario_1_fitness_is_minus_the_cost() -> None:
    outcome = score_episode(FIG1, 1, DET, 0.0, RandomStream.for_episode(0, 5))
    w, ticks = play(FIG1, [0], DET, RandomStream.for_episode(0, 5))
    assert outcome.fitness == -episode_cost(w, 14, 0.0)
    assert outcome.ticks == ticks and outcome.time == w.time


def test_fig1_tree_solves_scenario_1_in_the_expected_time() -> None:
    w, ticks = play(FIG1, [0], DET, RandomStream.for_episode(0, 0))
    assert w.task_done() and w.held == NO_CUBE
    assert ticks < 60
    assert -episode_cost(w, 14, 0.0) == pytest.approx(-15.01, abs=0.05)


def test_custom_fault_levels_are_checked() -> None:
    with pytest.raises(ValueError):
        FaultLevel("bad", drop=1.5)
    with pytest.raises(ValueError):
        FaultLevel("bad", lost=float("nan"))


# ----- properties over random trees -----


def _node(kind: str, children: list[tuple[str, ...]]) -> tuple[str, ...]:
    return (kind, *(token for child in children for token in child), ")")


RANDOM_TREES = st.recursive(
    st.sampled_from(VOCABULARY.leaves).map(lambda leaf: (leaf,)),
    lambda children: st.builds(_node, st.sampled_from(["s(", "f("]), st.lists(children, min_size=1, max_size=5)),
    max_leaves=25,
)


@settings(max_examples=150, deadline=None)
@given(RANDOM_TREES, st.sampled_from([(0,), (1,), (2,), (0, 1, 2)]), st.sampled_from(sorted(FAULT_LEVELS)))
def test_any_tree_plays_a_consistent_episode(tree: tuple[str, ...], layout: tuple[int, ...], level: str) -> None:
    faults = FAULT_LEVELS[level]
    w, ticks = play(tree, list(layout), faults, RandomStream.for_episode(11, 2))
    assert 1 <= ticks <= 60
    assert w.time >= 0.0 and w.failure_sum >= 0.0
    # the feedback was refreshed after the last change of any cube or of the robot's pose
    for index, cube in enumerate(w.cubes):
        assert w.goal_distance[index] == pytest.approx(math.dist(cube, geo.CUBE_GOAL))
        assert w.robot_cube_distance[index] == pytest.approx(dist((w.x, w.y), (cube[0], cube[1])))
    if w.held != NO_CUBE:
        assert w.arm == ARM_PICK
    length = tree_length(tree)
    cost = episode_cost(w, length, 150.0)
    assert math.isfinite(cost) and cost >= 0.5 * length
    again, _ = play(tree, list(layout), faults, RandomStream.for_episode(11, 2))
    assert episode_cost(again, length, 150.0) == cost
