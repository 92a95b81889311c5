"""Repairing a plan on the run's own level: each kind of expansion, what is kept and why it
stops, reproducibility, the structural rules and the pool, the configuration switch and
``evobt plan``."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

import evobt
from checked_tasks import FloorCupTask
from evobt.cli import main
from evobt.engine import Condition
from evobt.errors import EvobtError
from evobt.genome import rule_violations
from evobt.gp import make_config
from evobt.plan import make_plan
from evobt.plan.prepare import shortest_runs
from evobt.plan.repair import _by_chance, _gain, repair_seed
from evobt.plan.shape import Control, Step, mark, normalize, to_tokens, without
from evobt.tasks import ActionRule, EpisodeOutcome, Pool, load_task
from evobt.tasks.bricks.clutter import SOLVED_TREE as CLUTTER_SOLVED
from evobt.tasks.pickplace.task import PickPlaceTask
from test_plan import VOCABULARY, DoorTask

FRESH = 20260101
"""The seed of the fresh episodes a repaired plan is judged on (none of those it was repaired on)."""


def fresh(plan_text: str, task, level: str, episodes: int = 1000) -> evobt.Evaluation:
    return evobt.evaluate(plan_text, task=task, faults=level, episodes=episodes, seed=FRESH)


def within_the_rules(plan, task) -> bool:
    return rule_violations(plan.tree, task.vocabulary, set(task.pools[plan.pool].leaves)) == []


# ----- the parts -----


def test_shortest_runs_end_in_different_states_in_breadth_first_order() -> None:
    rules = [ActionRule("place", ("held",), ("placed",), ("held",)),
             ActionRule("drop", ("held",), ("down",), ("held",)), ActionRule("take", (), ("held",))]
    runs = shortest_runs(frozenset({"held"}), lambda state: "held" not in state, rules, 4)
    assert [[rule.action for rule in run] for run in runs] == [["place"], ["drop"]]
    assert shortest_runs(frozenset(), lambda state: "held" not in state, rules, 4) == [[]]
    assert shortest_runs(frozenset(), lambda state: "flying" in state, rules, 4) == []


def test_a_repair_is_kept_only_for_a_gain_luck_would_seldom_give() -> None:
    done, failed = (1.0, True), (0.0, False)
    assert _gain([done, done, failed], [failed, done, done]) == (1, 1, 0.0)
    assert _by_chance(5, 0) == 1 / 32 and _by_chance(4, 0) == 1 / 16 and _by_chance(0, 0) == 1.0
    assert _by_chance(7, 1) < 0.05 < _by_chance(6, 2)


def test_what_a_repair_put_in_can_be_taken_out_again() -> None:
    planned = Control("s(", [Step("door_open?"), Step("walk")])
    tree = Control("s(", [mark(Control("f(", [Step("has_key?"), Step("fetch_key")]), 2), *planned.children])
    assert to_tokens(normalize(without(tree, 2), set(VOCABULARY.conditions))) == ("s(", "door_open?", "walk", ")")
    assert to_tokens(without(tree, 1)) == to_tokens(tree)


def test_the_sampled_episodes_are_none_of_those_learning_scores() -> None:
    """A run with seed s learns on the episodes of seed s and is judged on those of its
    final seed; repair plays those of a seed of its own."""
    from evobt.learn.session import final_episode_seed

    used = {seed for seed in range(100)} | {final_episode_seed(seed) for seed in range(100)}
    assert not {repair_seed(seed) for seed in range(100)} & used


# ----- the expansions -----


def test_a_rule_whose_need_only_the_world_makes_true_is_used_where_it_holds() -> None:
    """The cup slips to the floor, which no action does: the tidy plan never picks it up
    from there; the repaired one does, guarded by the condition only the world makes true."""
    task = FloorCupTask()
    tidy = make_plan(task)
    repaired = make_plan(task, repair=True, seed=1)
    assert "pick_from_floor" not in tidy.text
    assert "s( cup_on_floor? pick_from_floor )" in repaired.text and within_the_rules(repaired, task)
    assert fresh(tidy.text, task, "slippery").completed_fraction < 0.7 < 0.95 < fresh(repaired.text, task,
                                                                                     "slippery").completed_fraction


def test_bricks_clutter_is_repaired_by_clearing_what_is_in_the_way() -> None:
    """Guarded runs of actions that undo what blocks a later step (a brick on the goal spot,
    on the brick to pick), put before blue is picked: the repaired plan is as good as the
    hand-written robust tree on fresh episodes."""
    task = load_task("bricks-clutter")
    plan = make_plan(task, faults="noisy", repair=True, seed=1)
    assert plan.repair.completed == plan.repair.episodes > plan.repair.completed_before
    assert plan.repair.outcome == "it completes every sampled episode"
    for brick in ("green", "red", "yellow"):
        assert f"f( {brick}_on_table? s( pick_{brick} put_down ) )" in plan.text
    assert within_the_rules(plan, task)
    repaired, robust = fresh(plan.text, task, "noisy", 300), fresh(CLUTTER_SOLVED, task, "noisy", 300)
    assert repaired.completed_fraction >= robust.completed_fraction - 0.01 >= 0.95


def test_a_run_of_actions_moves_left_of_what_it_conflicts_with() -> None:
    """The plate in the microwave must come out before the mug is picked (the hand holds one
    thing): the run that stows it goes left of the mug's branch; the mug on the floor gets
    the rule that needs what only the world makes true."""
    task = load_task("microwave")
    plan = make_plan(task, faults="noisy", repair=True, seed=1)
    stow = plan.text.index("f( plate_in_cupboard? s( open_door take_plate stow_plate ) )")
    assert stow < plan.text.index("f( holding_mug?") and "pick_mug_from_floor" in plan.text
    assert within_the_rules(plan, task)
    assert fresh(plan.text, task, "noisy").completed_fraction > 0.95


@pytest.mark.parametrize("level", ["floor", "slips", "noisy"])
def test_an_action_the_world_made_impossible_gets_the_way_the_world_made_possible(level: str) -> None:
    """The courier's ``pick`` needs only the robot at the table, so where the parcel lies on
    the floor (from the start, or after a slip on the way to the shelf) it fails with every
    declared need holding, as a fault would make it fail. ``pick_from_floor`` needs what only
    the world makes true, and that holds there: repair tries it, and keeps it."""
    from evobt.tasks.courier import SOLVED_TREE

    task = load_task("courier")
    tidy, plan = make_plan(task), make_plan(task, faults=level, repair=True, seed=1)
    assert "pick_from_floor" not in tidy.text
    assert "f( holding? s( parcel_on_floor? pick_from_floor ) s( f( at_table? go_to_table ) pick ) )" in plan.text
    assert plan.repair.outcome == "it completes every sampled episode" and within_the_rules(plan, task)
    assert fresh(tidy.text, task, level).completed_fraction < 0.8
    robust = fresh(SOLVED_TREE, task, level).completed_fraction
    assert fresh(plan.text, task, level).completed_fraction >= robust - 0.01 >= 0.95


class WindyDoor(DoorTask):
    """Walking through fails at random, which no rule can undo."""

    fault_levels = {"deterministic": 0.0, "windy": 0.5}
    pools = {"all": Pool("all", "every leaf", VOCABULARY)}

    def make_behavior(self, token, world):
        if token != "walk":
            return super().make_behavior(token, world)
        return Condition(lambda: world.door_open and world.stream.random() >= world.wind and _through(world))

    def reset(self, faults, stream):
        world = super().reset(faults, stream)
        world.wind = faults
        return world

    def outcome(self, world, tree, ticks) -> EpisodeOutcome:
        return EpisodeOutcome(100.0 * world.through - len(tree), world.through, 0.0, ticks)


def _through(world) -> bool:
    world.through = True
    return True


def test_episodes_that_fail_by_faults_alone_are_left_as_they_are() -> None:
    task = WindyDoor()
    plan = make_plan(task, faults="windy", repair=True, seed=2)
    assert plan.tree == make_plan(task).tree and plan.repair.expansions == 0
    assert plan.repair.outcome.endswith("fail by faults")
    assert plan.repair.completed == plan.repair.completed_before < plan.repair.episodes


def test_a_level_where_nothing_fails_is_not_repaired() -> None:
    plan = make_plan(PickPlaceTask(3), faults="deterministic", repair=True, seed=4)
    assert plan.repair is None and plan.tree == make_plan(PickPlaceTask(3), faults="deterministic").tree


def test_the_paper_task_plan_gains_where_localisation_is_lost_and_loses_nothing_elsewhere() -> None:
    """At stoch3 the tidy plan carries the cube without localising again; the repaired one
    localises before moving to the place table."""
    task = PickPlaceTask(1)
    tidy, repaired = make_plan(task, faults="stoch3"), make_plan(task, faults="stoch3", repair=True, seed=1)
    assert "localise move_place" in repaired.text and "localise move_place" not in tidy.text
    before = evobt.evaluate(tidy.text, scenario=1, faults="stoch3", episodes=4000, seed=FRESH)
    after = evobt.evaluate(repaired.text, scenario=1, faults="stoch3", episodes=4000, seed=FRESH)
    assert after.completed_fraction > before.completed_fraction + 0.05
    assert after.fitness_mean > before.fitness_mean


def test_repair_is_reproducible_and_draws_from_its_seed() -> None:
    task = FloorCupTask()
    first, again = (make_plan(task, repair=True, seed=7) for _ in range(2))
    assert first == again and first.repair.seed == 7 and first.repair.played > first.repair.episodes
    other = make_plan(task, repair=True, seed=8)
    assert other.repair.completed_before != first.repair.completed_before or other.repair.played != first.repair.played


# ----- where the repaired plan is used -----


def test_the_default_preset_starts_from_the_repaired_plan_and_older_presets_do_not() -> None:
    task = PickPlaceTask(1)
    default = make_config({"scenario": 1, "faults": "stoch3", "seed": 5})
    assert default.plan_repair and default.to_dict()["plan_repair"] is True
    assert default.initial_trees == (make_plan(task, faults="stoch3", repair=True, seed=5).text,)
    for preset in ("plan-racing", "plan-alternatives-racing-polish-branches"):
        older = make_config({"preset": preset, "scenario": 1, "faults": "stoch3", "seed": 5})
        assert not older.plan_repair and "plan_repair" not in older.to_dict()
        assert older.initial_trees == (make_plan(task, faults="stoch3").text,)
    assert "plan_repair" not in make_config({"preset": "paper"}).to_dict()
    with pytest.raises(EvobtError, match="plan_repair must be true or false"):
        make_config({"plan_repair": "yes"})


def test_init_plan_follows_the_switch() -> None:
    from evobt.cli.init_sources import initial_trees

    task = load_task("microwave")
    repaired = make_config({"task": "microwave", "preset": "paper", "plan_repair": True, "seed": 3})
    tidy = make_config({"task": "microwave", "preset": "paper", "seed": 3})
    assert initial_trees(["plan"], repaired) == [make_plan(task, faults="noisy", repair=True, seed=3).text]
    assert initial_trees(["plan"], tidy) == [make_plan(task, faults="noisy").text]


# ----- the command -----


def plan_cli(*args: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(["plan", *args])
        except SystemExit as exit_:
            code = int(exit_.code or 0)
    return code, out.getvalue(), err.getvalue()


def test_plan_prints_a_repaired_tree_for_bricks_clutter_that_completes_its_noisy_level() -> None:
    code, out, err = plan_cli("--task", "bricks-clutter", "--faults", "noisy")
    assert code == 0 and err.startswith("repaired on 100 sampled episodes of 'noisy' (seed 0): it completes")
    task = load_task("bricks-clutter")
    assert fresh(out.strip(), task, "noisy").completed_fraction >= 0.95


def test_plan_tidy_json_and_seed() -> None:
    code, out, err = plan_cli("--task", "microwave", "--tidy")
    assert code == 0 and err == "" and out.strip() == make_plan(load_task("microwave")).text
    code, out, _ = plan_cli("--task", "microwave", "--faults", "hard", "--seed", "7", "--json")
    record = json.loads(out)
    plan = make_plan(load_task("microwave"), faults="hard", repair=True, seed=7)
    assert record["text"] == plan.text and record["repair"]["seed"] == 7
    assert record["repair"]["completed"] == plan.repair.completed and record["repair"]["level"] == "hard"
    code, _, err = plan_cli("--seed", "-3")
    assert code == 2 and "--seed" in err and err.count("\n") == 1


def test_the_tidy_plan_stops_at_a_condition_only_the_world_makes_true() -> None:
    class FloorOnly(FloorCupTask):
        pools = {"all": FloorCupTask.pools["all"],
                 "floor": Pool("floor", "no grasp", FloorCupTask.vocabulary.restricted(
                     ["cup_on_shelf?", "holding?", "cup_on_floor?", "pick_from_floor", "place_on_shelf"]))}

    plan = make_plan(FloorOnly(), pool="floor")
    assert not plan.reached and plan.stopped == "only the world makes 'cup_on_floor?' true"
    assert plan.text == "f( cup_on_shelf? s( f( holding? s( cup_on_floor? pick_from_floor ) ) place_on_shelf ) )"


def test_a_recorded_trace_keeps_what_held_as_each_leaf_was_first_and_last_ticked() -> None:
    from evobt.plan.trace import simulate

    task = DoorTask()
    walk, key = Step("walk"), Step("has_key?")
    tree = Control("s(", [Control("f(", [key, Step("fetch_key")]), Step("open_door"), walk])
    trace = simulate(task, "deterministic", task.planning_model, tree, ("through?",), record=True)
    first, last = trace.seen[id(key)]
    assert "has_key?" not in first and "has_key?" in last
    assert trace.seen[id(walk)][0] >= {"has_key?", "door_open?"}
    assert simulate(task, "deterministic", task.planning_model, tree, ("through?",)).seen == {}


def test_a_simulator_that_fails_while_repairing_is_one_error() -> None:
    class Breaks(WindyDoor):
        def score_episode(self, tree, faults, stream):
            raise ZeroDivisionError("division by zero")

    with pytest.raises(EvobtError, match="simulator failed while repairing the plan: ZeroDivisionError"):
        make_plan(Breaks(), faults="windy", repair=True)


def test_the_paper_task_repairs_alike_on_the_compiled_evaluator_and_on_its_own_episodes(monkeypatch) -> None:
    """Sampled episodes are played by the evaluator registry (compiled for the paper's
    task); the task's own ``score_episode`` gives the same outcomes, so the same plan."""
    import evobt.plan.scoring as scoring

    task = PickPlaceTask(1)
    registered = make_plan(task, faults="stoch3", repair=True, seed=2)
    monkeypatch.setattr(scoring, "_scorers", [])
    assert make_plan(task, faults="stoch3", repair=True, seed=2) == registered


def test_a_task_with_expensive_episodes_is_repaired_on_its_planning_task() -> None:
    """MuJoCo plans on the state machine, and repairs on its episodes too: the same plan,
    at the state machine's speed."""
    pytest.importorskip("mujoco")
    task = load_task("mujoco")
    assert isinstance(task.planning_task, PickPlaceTask)
    plan = make_plan(task, faults="stoch3", repair=True, seed=1)
    assert plan.tree == make_plan(PickPlaceTask(1), faults="stoch3", repair=True, seed=1).tree
