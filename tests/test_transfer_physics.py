"""The MuJoCo simulator's parts: grasping, placing, faults, localisation, broken trees."""

from __future__ import annotations

import math
import os
import subprocess
import sys

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
pytest.importorskip("mujoco")

from evobt.genome.forms import read_tree  # noqa: E402
from evobt.rng import RandomStream  # noqa: E402
from evobt.sims.mujoco import controllers  # noqa: E402
from evobt.sims.mujoco.episode import mujoco_episode, play_mujoco  # noqa: E402
from evobt.sims.mujoco.goal import GOAL_TOLERANCE_M  # noqa: E402
from evobt.sims.mujoco.robot import HEAD_DOWN_RAD, HEAD_UP_RAD, TUCKED  # noqa: E402
from evobt.sims.mujoco.scene import CUBE_HALF_M, TABLE_TOP_M, pose_yaw  # noqa: E402
from evobt.sims.mujoco.world import MujocoWorld  # noqa: E402
from evobt.tasks.pickplace import world as layout  # noqa: E402
from evobt.tasks.pickplace.behaviors import VOCABULARY  # noqa: E402
from evobt.tasks.pickplace.faults import fault_level  # noqa: E402

DETERMINISTIC = fault_level("deterministic")
FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"


def finish(w: MujocoWorld, controller) -> bool:
    result = w.run(controller, 60.0)
    assert result is not None, "the controller did not finish within a minute"
    return result


def world_at_pick_table(head: float = HEAD_DOWN_RAD) -> MujocoWorld:
    """A deterministic world with the robot standing at pick table 0, arm tucked."""
    w = MujocoWorld([0], DETERMINISTIC, RandomStream.for_episode(0, 0))
    x, y = layout.POSES[layout.PICK_TABLE_0]
    w.robot.set_pose(x, y, pose_yaw(layout.PICK_TABLE_0))
    w.data.qpos[w.robot.qpos["head_tilt"]] = head
    w.data.qpos[w.robot.qpos["arm_lift"]] = TUCKED.lift
    w.data.qpos[w.robot.qpos["arm_reach"]] = TUCKED.reach
    w.mj.mj_forward(w.model, w.data)
    w.robot.hold_still()
    assert finish(w, controllers.arm_to(w, TUCKED, "tuck"))
    return w


def resting_on_table(w: MujocoWorld) -> bool:
    return abs(w.cube_position(0)[2] - (TABLE_TOP_M + CUBE_HALF_M)) < 0.01


def test_a_grasp_holds_until_the_gripper_opens() -> None:
    w = world_at_pick_table()
    assert finish(w, controllers.pick(w, slip=False))
    assert w.held_cube() == 0 and w.cube_position(0)[2] > TABLE_TOP_M + 0.08
    w.open_gripper()
    for _ in range(40):
        w.advance()
    assert w.held_cube() is None and resting_on_table(w)


def test_a_slipping_pick_fails_and_leaves_the_cube_on_the_table() -> None:
    w = world_at_pick_table()
    assert not finish(w, controllers.pick(w, slip=True))
    assert w.held_cube() is None and resting_on_table(w)
    assert controllers.tucked(w)


def test_pick_needs_the_cube_in_the_head_camera_view() -> None:
    w = world_at_pick_table(head=HEAD_UP_RAD)
    assert not finish(w, controllers.pick(w, slip=False))
    assert w.held_cube() is None


def test_localisation_converges_near_the_true_pose_and_glare_prevents_it() -> None:
    w = MujocoWorld([0], fault_level("deterministic"), RandomStream.for_episode(3, 1))
    assert finish(w, controllers.localise(w, glare=False))
    x, y, yaw = w.robot.pose()
    ex, ey, eyaw = w.filter.estimate()
    assert math.hypot(ex - x, ey - y) < 0.2 and abs(math.remainder(eyaw - yaw, 2 * math.pi)) < 0.1
    assert not finish(w, controllers.localise(w, glare=True))
    assert not w.filter.converged


@pytest.mark.parametrize(
    ("tree", "failing_action"),
    [
        (FIG1.replace("localise ", ""), "move_pick0"),
        (FIG1.replace("tuck ", ""), "move_pick0"),
        (FIG1.replace("down pick move_place place", "pick move_place down place"), "pick"),
    ],
    ids=["no-localise", "no-tuck", "no-down-before-pick"],
)
def test_trees_missing_a_needed_step_fail_in_physics(tree: str, failing_action: str) -> None:
    outcome = mujoco_episode(read_tree(tree, VOCABULARY), 1, DETERMINISTIC, RandomStream.for_episode(0, 0))
    assert not outcome.completed
    assert outcome.failures.get(failing_action, 0) >= 1


@pytest.mark.parametrize(
    "tree",
    [
        FIG1,
        "f( task_done? s( f( have_block? s( localise up tuck move_pick0 down pick ) ) up move_place down place ) )",
    ],
    ids=["fig1", "have-block-guards-the-pick"],
)
def test_solutions_complete_with_the_cube_on_the_goal(tree: str) -> None:
    """The second tree checks have_block? on every tick of the pick: the cube only counts as
    held once it is lifted, so the pick is not cut short when the fingers first touch it."""
    outcome = mujoco_episode(read_tree(tree, VOCABULARY), 1, DETERMINISTIC, RandomStream.for_episode(0, 1))
    assert outcome.completed and outcome.failures == {}
    assert 30.0 < outcome.time < 200.0


def test_importing_evobt_and_its_cli_does_not_import_mujoco() -> None:
    code = "import sys, evobt, evobt.cli; evobt.cli.build_parser(); print('mujoco' in sys.modules)"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


def test_three_cubes_end_side_by_side_on_the_goal() -> None:
    """Scenario 3: every cube must rest on the place table near the goal, so a place sets a
    cube down beside those already there instead of onto them."""
    picks = " ".join(f"f( cube{k}_placed? s( up tuck move_pick{k} down pick ) )" for k in range(3))
    tree = f"f( task_done? s( localise f( have_block? s( {picks} ) ) up move_place down place ) )"
    outcome = mujoco_episode(read_tree(tree, VOCABULARY), 3, DETERMINISTIC, RandomStream.for_episode(0, 0))
    assert outcome.completed


def test_a_table_counts_as_visited_only_after_the_pick_attempt() -> None:
    """Scenario 2's search: were table 0 marked visited when the pick there starts, the tree
    would abandon that pick half-way; the cube here is at pick table 1."""
    visits = " ".join(f"f( table{k}_visited? s( up tuck move_pick{k} down pick ) )" for k in range(3))
    text = f"f( task_done? s( localise f( have_block? s( {visits} ) ) up move_place down place ) )"
    w, _ = play_mujoco(read_tree(text, VOCABULARY), [1], DETERMINISTIC, RandomStream.for_episode(0, 0))
    assert w.task_done()
    assert w.visited == [True, True, False]
    assert w.failures == {"pick": 1}


def test_compiled_ray_casting_gives_the_numpy_ranges_bit_for_bit() -> None:
    """Poses all over the room (some inside boxes, some looking along an axis), as the filter casts them."""
    import numpy as np

    from evobt.sims.mujoco import localisation
    from evobt.sims.mujoco.scene import LAYOUT

    assert localisation._compiled is not None, "the compiled ray casting was not built"
    rng = np.random.default_rng(5)
    poses = np.column_stack((rng.uniform(-5.6, 5.6, 700), rng.uniform(-13.6, 8.6, 700), rng.uniform(-4, 4, 700)))
    poses[:100, 2] = np.pi / 2
    ranges = localisation.RangeMap(LAYOUT)
    compiled = ranges.expected(poses, localisation.SCAN_ANGLES)
    assert np.array_equal(compiled, ranges.numpy_ranges(poses, localisation.SCAN_ANGLES))
    assert (compiled == 0).any() and (compiled == localisation.MAX_RANGE_M).any()


def test_a_held_cube_stays_in_the_grasp_through_localisation_sweeps() -> None:
    """Three full turns of the base with the cube in hand: friction alone let it creep out
    of the pads (4 cm, then it fell); the grasp holds it where it was picked."""
    w = world_at_pick_table()
    assert finish(w, controllers.pick(w, slip=False))
    hand = w.model.body("hand").id

    def offset() -> float:
        return float(np.linalg.norm(w.cube_position(0) - w.data.xpos[hand]))

    before = offset()
    for _ in range(3):
        w.run(controllers.localise(w, glare=False), 30.0)
    assert w.held_cube() == 0
    assert abs(offset() - before) < 0.002


def test_a_place_aims_at_the_goal_and_beside_the_cubes_already_there() -> None:
    goal = (layout.CUBE_GOAL[0], layout.CUBE_GOAL[1])
    base = (goal[0] - 0.6, goal[1])

    def landing(spot: tuple[float, float], held: tuple[float, float]) -> tuple[float, float]:
        return controllers.landing_spot(base, held, *spot)

    held = (goal[0], goal[1] + 0.04)
    alone = controllers.place_spot(base, held, [], goal)
    assert alone is not None and math.dist(landing(alone, held), goal) < 0.01
    at_table = controllers.place_spot(base, held, [], held)
    assert at_table == (0.0, 0.0)
    placed = [(goal[0], goal[1] + 0.065), (goal[0], goal[1] - 0.065), goal]
    third = controllers.place_spot(base, goal, placed, goal)
    assert third is not None
    spot = landing(third, goal)
    assert all(math.dist(spot, other) > controllers.PLACE_CLEARANCE_M for other in placed)
    assert math.dist(spot, goal) < GOAL_TOLERANCE_M - 0.02
    crowded = [(goal[0] + dx, goal[1] + dy) for dx in (0.0, 0.035, 0.065) for dy in (-0.065, -0.035, 0.0, 0.035, 0.065)]
    assert controllers.place_spot(base, goal, crowded, goal) is None


def test_a_move_to_where_the_robot_stands_succeeds_even_when_not_ready_to_drive() -> None:
    """As the state machine's move does: a ``move_pick0`` right after a ``pick`` there, head
    still down, succeeds (it failed, and a tree that tried it again looped until the ticks
    ran out); a move elsewhere still needs the head up."""
    from evobt.sims.mujoco.faults import MoveFaults

    w = world_at_pick_table(head=HEAD_UP_RAD)
    assert w.run(controllers.localise(w, glare=False), 30.0)
    assert finish(w, controllers.head_to(w, HEAD_DOWN_RAD))
    assert finish(w, controllers.pick(w, slip=False)) and w.held_cube() == 0
    calm = MoveFaults(drop=False, lost=False)
    here, here_yaw = layout.POSES[layout.PICK_TABLE_0], pose_yaw(layout.PICK_TABLE_0)
    assert finish(w, controllers.navigate(w, here, here_yaw, calm))
    there, there_yaw = layout.POSES[layout.PLACE_TABLE], pose_yaw(layout.PLACE_TABLE)
    assert not finish(w, controllers.navigate(w, there, there_yaw, calm))
    assert w.held_cube() == 0


def test_a_pick_that_turns_to_an_off_centre_cube_still_counts_as_at_the_table() -> None:
    """A cube lying 0.3 m to the side turns the base by about 0.4 rad as the pick faces it.
    The move's memory is kept and a move to the same table, head still down, succeeds (it
    failed: the tree's move and pick alternated until the ticks ran out); a move elsewhere
    still needs the head up."""
    from evobt.sims.mujoco.faults import MoveFaults
    from evobt.sims.mujoco.localisation import wrap

    w = world_at_pick_table(head=HEAD_UP_RAD)
    assert w.run(controllers.localise(w, glare=False), 30.0)
    assert finish(w, controllers.head_to(w, HEAD_DOWN_RAD))
    cube_x = w.model.jnt_qposadr[w.model.joint("cube0").id]
    w.data.qpos[cube_x] += 0.3
    w.mj.mj_forward(w.model, w.data)
    yaw_before = w.robot.pose()[2]
    assert finish(w, controllers.pick(w, slip=False)) and w.held_cube() == 0
    assert abs(wrap(w.robot.pose()[2] - yaw_before)) > 0.35
    here, here_yaw = layout.POSES[layout.PICK_TABLE_0], pose_yaw(layout.PICK_TABLE_0)
    assert controllers.near_pose(w, here, here_yaw)
    calm = MoveFaults(drop=False, lost=False)
    assert finish(w, controllers.navigate(w, here, here_yaw, calm))
    there, there_yaw = layout.POSES[layout.PLACE_TABLE], pose_yaw(layout.PLACE_TABLE)
    assert not finish(w, controllers.navigate(w, there, there_yaw, calm))


def _synthetic_sweep(pf, range_map, pose: tuple[float, float, float]) -> bool:
    """A localisation sweep on the map's own ranges; whether it converges within 0.3 m of ``pose``."""
    from evobt.sims.mujoco.localisation import SCAN_ANGLES

    pf.start_global()
    x, y, yaw = pose
    step = controllers.TURN_RATE * controllers.SWEEP_SCAN_S / 5
    sweep = []
    for scan_index in range(controllers.SWEEP_SCANS):
        for _ in range(5):
            pf.predict(0.0, step)
            yaw += step
        ranges = range_map.expected(np.array([[x, y, yaw]]), SCAN_ANGLES)[0]
        pf.correct(ranges, controllers.sweep_sigma(scan_index))
        sweep.append((pf.turned, ranges))
    converged = pf.settle(sweep)
    ex, ey, _ = pf.estimate()
    return converged and math.hypot(ex - x, ey - y) < 0.3


@pytest.mark.parametrize(
    ("table", "sweeps", "needed"),
    [
        (layout.PICK_TABLE_0, 30, 27),
        (layout.PICK_TABLE_1, 8, 8),
        (layout.PICK_TABLE_2, 8, 8),
        (layout.PLACE_TABLE, 8, 8),
    ],
    ids=["pick0", "pick1", "pick2", "place"],
)
def test_a_global_sweep_converges_on_the_true_pose_at_every_table(table: int, sweeps: int, needed: int) -> None:
    """Cube 0's table looks like other places in the first wide scans: with tracking's
    tempering 24 of these 30 sweeps converged there, with the global sweep's 29."""
    from evobt.sims.mujoco.localisation import ParticleFilter, RangeMap
    from evobt.sims.mujoco.scene import LAYOUT

    rng = np.random.default_rng(1)
    range_map = RangeMap(LAYOUT)
    pf = ParticleFilter(range_map, rng, (0.0, 0.0, 0.0))
    x, y = layout.POSES[table]
    poses = [(x, y, pose_yaw(table) + rng.uniform(-0.3, 0.3)) for _ in range(sweeps)]
    right = sum(_synthetic_sweep(pf, range_map, pose) for pose in poses)
    assert right >= needed
