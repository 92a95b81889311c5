"""The planner: declarations checked, each expansion rule, the trees it plans, ``evobt plan``."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

import evobt
from evobt.engine import Condition
from evobt.errors import EvobtError
from evobt.genome import Vocabulary, rule_violations
from evobt.genome.forms import tokens_from_text
from evobt.plan import PlanError, make_plan, planning_level
from evobt.plan.prepare import shortest_preparation, usable_rules
from evobt.plan.shape import Control, Step, normalize, to_tokens
from evobt.tasks import ActionRule, EpisodeOutcome, PlanningModel, Pool, SimulatorTask, planning_model_from_toml
from evobt.tasks.pickplace.task import PickPlaceTask
from evobt.tasks.planning import planning_problems

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"


# ----- a small task of our own: a robot that opens a door and walks through -----


class Corridor:
    def __init__(self, stream) -> None:
        self.stream = stream
        self.door_open = self.through = self.has_key = False


def _fetch_key(world: Corridor) -> bool:
    world.has_key = True
    return True


def _open(world: Corridor) -> bool:
    world.door_open = world.door_open or world.has_key
    return world.door_open


def _walk(world: Corridor) -> bool:
    world.through = world.through or world.door_open
    return world.through


VOCABULARY = Vocabulary(("door_open?", "through?", "has_key?"), ("fetch_key", "open_door", "walk", "sing"))
DOOR_MODEL = PlanningModel(
    goal=("through?",),
    rules=(
        ActionRule("fetch_key", makes_true=("has_key?",)),
        ActionRule("open_door", needs=("has_key?",), makes_true=("door_open?",)),
        ActionRule("walk", needs=("door_open?",), makes_true=("through?",)),
    ),
)


class DoorTask(SimulatorTask):
    name = "door"
    vocabulary = VOCABULARY
    pools = {
        "all": Pool("all", "every leaf", VOCABULARY),
        "no-key-check": Pool("no-key-check", "cannot check the key", VOCABULARY.restricted(
            ["door_open?", "through?", "fetch_key", "open_door", "walk"])),
        "no-fetch": Pool("no-fetch", "cannot fetch the key", VOCABULARY.restricted(
            ["door_open?", "through?", "has_key?", "open_door", "walk"])),
    }
    default_pool = "all"
    fault_levels = {"deterministic": 0.0}
    default_faults = "deterministic"
    planning_model = DOOR_MODEL

    def reset(self, faults, stream) -> Corridor:
        return Corridor(stream)

    def make_behavior(self, token, world):
        answers = {"door_open?": lambda: world.door_open, "through?": lambda: world.through,
                   "has_key?": lambda: world.has_key, "fetch_key": lambda: _fetch_key(world),
                   "open_door": lambda: _open(world), "walk": lambda: _walk(world), "sing": lambda: True}
        return Condition(answers[token])

    def outcome(self, world, tree, ticks) -> EpisodeOutcome:
        return EpisodeOutcome(100.0 * world.through - len(tree), world.through, 0.0, ticks)


# ----- declarations -----


def test_a_sound_model_has_no_problems() -> None:
    assert planning_problems(DOOR_MODEL, VOCABULARY) == []
    assert evobt.check_task(DoorTask()) == []
    for scenario in (1, 2, 3):
        task = PickPlaceTask(scenario)
        assert planning_problems(task.planning_model, task.vocabulary) == []


@pytest.mark.parametrize(("model", "problem"), [
    (PlanningModel(("through?",), (ActionRule("jump", makes_true=("through?",)),)),
     "planning rule 1 (jump): 'jump' is not an action of the vocabulary"),
    (PlanningModel(("through?",), (ActionRule("walk", needs=("door_opn?",), makes_true=("through?",)),)),
     "planning rule 1 (walk): needs names 'door_opn?', neither a condition nor a declared fact"),
    (PlanningModel(("through?",), (ActionRule("open_door", makes_true=("door_open?",)),)),
     "planning: no action makes goal 'through?' true"),
    (PlanningModel(("through?",), (ActionRule("walk", needs=("warm",), makes_true=("through?",)),), facts=("warm",)),
     "planning: no action makes fact 'warm' true"),
    (PlanningModel(("through?",), (ActionRule("walk", needs=("door_open?",), makes_true=("through?", "door_open?")),)),
     "planning rule 1 (walk) needs 'door_open?', which only 'walk' makes true"),
    (PlanningModel(("walk?",), ()), "planning goal 'walk?' is not a condition of the vocabulary"),
    (PlanningModel((), ()), "the planning goal is empty"),
    (PlanningModel(("through?",), (ActionRule("walk", makes_true=("through?",)),), facts=("sing",)),
     "planning fact 'sing' is also a leaf of the vocabulary"),
    (PlanningModel(("through?",), (ActionRule("walk", makes_true=("through?",)), ActionRule("sing"))),
     "planning rule 2 (sing) changes nothing"),
    (PlanningModel(("through?",), (ActionRule("walk", makes_true=("through?",), tried="door_open?"),)),
     "planning rule 1 (walk): tried names 'door_open?', which must be a condition it makes true"),
    ({"goal": ["through?"]}, "planning_model is a dict, not an evobt.tasks.PlanningModel"),
])
def test_each_mistake_in_a_model_is_named(model: object, problem: str) -> None:
    problems = planning_problems(model, VOCABULARY)
    assert any(found.startswith(problem) for found in problems), problems


def test_check_task_reports_the_model_problems() -> None:
    class Broken(DoorTask):
        planning_model = PlanningModel(("through?",), (ActionRule("walk", needs=("door_opn?",),
                                                                  makes_true=("through?",)),))

    problems = evobt.check_task(Broken())
    assert any("'door_opn?', neither a condition nor a declared fact" in problem for problem in problems)


def test_a_model_reads_from_toml() -> None:
    model = planning_model_from_toml(
        'goal = ["through?"]\nfacts = ["warm"]\n'
        '[[rule]]\naction = "walk"\nneeds = ["door_open?"]\nmakes_true = ["through?"]\nmakes_false = ["warm"]\n')
    assert model == PlanningModel(("through?",), (ActionRule("walk", ("door_open?",), ("through?",), ("warm",)),),
                                  ("warm",))
    uncertain = planning_model_from_toml(
        'goal = ["through?"]\n[[rule]]\naction = "walk"\nmakes_true = ["through?"]\ntried = "through?"\n')
    assert uncertain.rules == (ActionRule("walk", makes_true=("through?",), tried="through?"),)


@pytest.mark.parametrize(("text", "problem"), [
    ("goal = [", "is not valid TOML"),
    ('[[rule]]\naction = "walk"\nmakes_true = ["through?"]\ntried = ["through?"]',
     "rule 1: 'tried' must name a condition"),
    ("goals = []", "unknown key 'goals'"),
    ('goal = "through?"', "'goal' must be a list of names"),
    ('[[rule]]\naction = "walk"\nneeds = "x?"', "rule 1: 'needs' must be a list of names"),
    ('[[rule]]\nneeds = []', "rule 1: 'action' must name an action"),
    ('[[rule]]\naction = "walk"\nwhen = []', "rule 1: unknown key 'when'"),
])
def test_a_bad_toml_model_is_one_error(text: str, problem: str) -> None:
    with pytest.raises(EvobtError, match=problem):
        planning_model_from_toml(text)


# ----- the parts -----


def test_normalize_keeps_the_structural_rules() -> None:
    walk, door = Step("walk"), Step("door_open?")
    tree = Control("s(", [Control("s(", [door, Step("door_open?"), walk]), Control("f(", [Step("sing")])])
    assert to_tokens(normalize(tree, {"door_open?"})) == ("s(", "door_open?", "walk", "sing", ")")
    assert normalize(Control("f(", [walk]), set()) is walk


def test_the_shortest_preparation_respects_needs_and_undoing() -> None:
    rules = [ActionRule("up", makes_true=("head_up",), makes_false=("head_down",)),
             ActionRule("down", makes_true=("head_down",), makes_false=("head_up",)),
             ActionRule("move", needs=("head_up",), makes_true=("there",))]
    found = shortest_preparation(frozenset(), {"there", "head_down"}, rules)
    assert [rule.action for rule in found] == ["up", "move", "down"]
    assert shortest_preparation(frozenset({"there"}), {"there"}, rules) == []
    assert shortest_preparation(frozenset(), {"elsewhere"}, rules) is None
    assert [rule.action for rule in usable_rules(rules, {"up", "move"}, {"there"})] == ["up"]


def test_the_planning_level_is_the_nominal_one() -> None:
    assert planning_level(PickPlaceTask(), "stoch3") == "deterministic"
    assert planning_level(PickPlaceTask(), "deterministic") == "deterministic"


# ----- the expansions -----


def test_a_failing_condition_becomes_a_fallback_with_its_achiever() -> None:
    plan = make_plan(DoorTask())
    assert plan.text == "f( through? s( f( door_open? s( f( has_key? fetch_key ) open_door ) ) walk ) )"
    assert plan.reached and plan.expansions == 3 and plan.goal == ("through?",)


def test_an_unchecked_need_is_brought_about_by_an_action_before() -> None:
    plan = make_plan(DoorTask(), pool="no-key-check")
    assert plan.text == "f( through? s( f( door_open? s( fetch_key open_door ) ) walk ) )"
    assert plan.reached


def test_a_condition_no_action_of_the_pool_makes_true_is_one_error() -> None:
    with pytest.raises(PlanError, match="no action in pool 'no-fetch' makes 'has_key\\?' true"):
        make_plan(DoorTask(), pool="no-fetch")


def test_a_goal_that_holds_is_still_a_valid_tree() -> None:
    plan = make_plan(DoorTask(), goal=["through?", "door_open?"])
    assert not rule_violations(plan.tree, VOCABULARY)
    assert plan.reached


@pytest.mark.parametrize(("kwargs", "problem"), [
    ({"goal": ["nowhere?"]}, "goal 'nowhere\\?' is not a condition of task 'door'"),
    ({"goal": ["has_key?"], "pool": "no-key-check"}, "goal 'has_key\\?' is not in pool 'no-key-check'"),
    ({"pool": "most"}, "unknown pool 'most'"),
    ({"faults": "windy"}, "unknown fault level 'windy'"),
])
def test_bad_requests_are_one_error(kwargs: dict, problem: str) -> None:
    with pytest.raises(PlanError, match=problem):
        make_plan(DoorTask(), **kwargs)


def test_a_task_without_declarations_cannot_be_planned() -> None:
    class Undeclared(DoorTask):
        planning_model = None

    with pytest.raises(PlanError, match="declares no preconditions and effects"):
        make_plan(Undeclared())


# ----- the paper's task -----


def _check_plan(scenario: int, faults: str, pool: str | None = None) -> evobt.Evaluation:
    task = PickPlaceTask(scenario)
    plan = make_plan(task, faults=faults, pool=pool)
    assert plan.reached, plan.stopped
    assert rule_violations(plan.tree, task.vocabulary, set(task.pools[plan.pool].leaves)) == []
    return evobt.evaluate(plan.text, scenario=scenario, faults="deterministic", episodes=1)


def test_scenario_1_plan_completes_and_is_near_the_experts_tree() -> None:
    plan = make_plan(PickPlaceTask(1), faults="stoch3")
    assert plan.text == ("f( task_done? s( f( have_block? s( localise tuck up move_pick0 down pick ) ) "
                         "up move_place down place ) )")
    result = _check_plan(1, "stoch3")
    expert = evobt.evaluate(FIG1, scenario=1, faults="deterministic", episodes=1)
    assert result.completed_fraction == 1.0
    assert expert.fitness_mean - 2 < result.fitness_mean < expert.fitness_mean


def test_the_noise_pools_check_what_they_can() -> None:
    plan = make_plan(PickPlaceTask(1), faults="deterministic", pool="scenario1-low-noise")
    assert "f( localised? localise )" in plan.text and "f( tucked? tuck )" in plan.text
    assert _check_plan(1, "deterministic", "scenario1-low-noise").completed_fraction == 1.0


def test_scenario_3_plan_places_the_three_cubes() -> None:
    plan = make_plan(PickPlaceTask(3), faults="deterministic")
    assert [token for token in plan.tree if token.startswith("move_pick")] == ["move_pick0", "move_pick1", "move_pick2"]
    assert _check_plan(3, "deterministic").completed_fraction == 1.0


TABLE_SEARCH_PLAN = (
    "f( task_done? s( f( have_block? s( f( table0_visited? s( localise tuck up move_pick0 down pick ) ) "
    "f( table1_visited? s( localise tuck up move_pick1 down pick ) ) "
    "f( table2_visited? s( localise tuck up move_pick2 down pick ) ) ) ) up move_place down place ) )"
)


def test_scenario_2_plan_tries_the_tables_in_turn() -> None:
    """Each pick is uncertain (the cube lies at one table of three, which no condition
    tells) and marks its table visited: the plan goes to each unvisited table in turn."""
    plan = make_plan(PickPlaceTask(2), faults="stoch3")
    assert plan.reached and plan.text == TABLE_SEARCH_PLAN
    assert _check_plan(2, "stoch3").completed_fraction == 1.0  # every layout, without faults


def test_without_alternatives_scenario_2_is_planned_for_the_first_table() -> None:
    """The plan the plan-racing presets start from, kept as it was; it fails two layouts of three."""
    one_table = ("f( task_done? s( f( have_block? s( localise tuck up move_pick0 down pick ) ) "
                 "up move_place down place ) )")
    assert make_plan(PickPlaceTask(2), faults="stoch3", alternatives=False).text == one_table
    assert evobt.evaluate(one_table, scenario=2, faults="deterministic", episodes=1).completed_fraction == 0.0
    for scenario in (1, 3):  # no uncertain rules there: the same plan either way
        task = PickPlaceTask(scenario)
        assert make_plan(task, alternatives=False).tree == make_plan(task).tree


def test_alternatives_need_marks_the_pool_can_check() -> None:
    """Without the tablek_visited? conditions a tree cannot tell which table it tried: one pick only."""
    plan = make_plan(PickPlaceTask(2), faults="deterministic", pool="scenario1")
    assert "visited?" not in plan.text and plan.text.count("move_pick") == 1


def test_the_plan_is_made_by_watching_the_simulator() -> None:
    """A tree the rules allow but whose planned episode fails is reported, not hidden."""
    class Stuck(DoorTask):
        def make_behavior(self, token, world):
            return Condition(lambda: False) if token == "walk" else super().make_behavior(token, world)

    plan = make_plan(Stuck())
    assert not plan.reached and "'walk'" in plan.stopped
    assert tokens_from_text(plan.text) == plan.tree


# ----- the brick tasks -----


@pytest.mark.parametrize("pool", ["necessary", "planning", "distractors"])
def test_the_bricks_plan_completes_every_deterministic_episode(pool: str) -> None:
    from evobt.tasks.registry import load_task

    task = load_task("bricks")
    plan = make_plan(task, faults="noisy", pool=pool)
    assert plan.reached and plan.level == "deterministic"
    assert rule_violations(plan.tree, task.vocabulary, set(task.pools[pool].leaves)) == []
    assert evobt.evaluate(plan.text, task=task, faults="deterministic", episodes=20).completed_fraction == 1.0


def test_a_plan_for_the_tidy_table_is_not_robust_on_the_cluttered_one() -> None:
    from evobt.tasks.bricks.clutter import SOLVED_TREE
    from evobt.tasks.registry import load_task

    task = load_task("bricks-clutter")
    plan = make_plan(task)
    assert plan.reached
    nominal = evobt.evaluate(plan.text, task=task, faults="deterministic", episodes=20)
    noisy = evobt.evaluate(plan.text, task=task, faults="noisy", episodes=400)
    robust = evobt.evaluate(SOLVED_TREE, task=task, faults="noisy", episodes=400)
    assert nominal.completed_fraction == 1.0
    assert noisy.completed_fraction < 0.7 < 0.95 < robust.completed_fraction


def test_bricks_learning_starts_from_the_plan(tmp_path: Path) -> None:
    result = evobt_cli("learn", "--task", "bricks", "--faults", "deterministic", "--init", "plan", "--preset", "paper",
                       "--generations", "2", "--quiet", "--out", str(tmp_path / "run"))
    assert result.returncode == 0, result.stderr
    from evobt.tasks.registry import load_task

    task = load_task("bricks")
    planned = evobt.evaluate(make_plan(task, faults="deterministic").text, task=task, faults="deterministic",
                             episodes=1)
    first = (tmp_path / "run" / "log.csv").read_text().splitlines()[1].split(",")
    assert float(first[2]) >= planned.fitness_mean > 300


# ----- the command -----


def evobt_cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "evobt", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120, check=False)


def test_plan_prints_a_tree_or_json() -> None:
    text = evobt_cli("plan", "--scenario", "1")
    assert text.returncode == 0 and text.stdout.startswith("f( task_done? s( f( have_block?")
    as_json = evobt_cli("plan", "--scenario", "1", "--faults", "stoch3", "--json")
    record = json.loads(as_json.stdout)
    assert record["reached"] and record["pool"] == "scenario1" and record["level"] == "deterministic"
    assert " ".join(record["tree"]) == text.stdout.strip()
    searched = evobt_cli("plan", "--scenario", "2").stdout.strip()
    first_only = evobt_cli("plan", "--scenario", "2", "--no-alternatives").stdout.strip()
    assert searched == TABLE_SEARCH_PLAN and first_only == make_plan(PickPlaceTask(2), alternatives=False).text


@pytest.mark.parametrize(("args", "problem"), [
    (("--goal", "foo?"), "goal 'foo?' is not a condition of task 'pickplace'"),
    (("--faults", "stoch4", "--pool", "scenario1-high-noise", "--goal", "table1_visited?"),
     "no action in pool 'scenario1-high-noise' makes 'table1_visited?' true"),
    (("--goal", "localised?"), "goal 'localised?' is not in pool 'scenario1'"),
    (("--task", "cup:Cup"), "cannot import task module 'cup'"),
    (("--task", "bricks", "--scenario", "2"), "task 'bricks' takes no scenario"),
])
def test_plan_errors_are_one_line_and_exit_2(args: tuple[str, ...], problem: str, tmp_path: Path) -> None:
    result = evobt_cli("plan", *args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    assert result.stderr.count("\n") == 1 and problem in result.stderr


USER_TASK = """
from evobt.tasks import ActionRule, PlanningModel
from test_plan_door import DoorTask


class Typo(DoorTask):
    planning_model = PlanningModel(("through?",), (ActionRule("walk", needs=("door_opn?",), makes_true=("through?",)),))
"""


def test_a_user_task_whose_declarations_name_no_condition_is_refused_in_one_line(tmp_path: Path) -> None:
    (tmp_path / "test_plan_door.py").write_text(Path(__file__).read_text(encoding="utf-8"), encoding="utf-8")
    (tmp_path / "typo_task.py").write_text(USER_TASK, encoding="utf-8")
    result = evobt_cli("plan", "--task", "typo_task:Typo", cwd=tmp_path)
    assert result.returncode == 2 and result.stderr.count("\n") == 1
    assert "'door_opn?', neither a condition nor a declared fact" in result.stderr
    good = evobt_cli("plan", "--task", "test_plan_door:DoorTask", "--pool", "no-key-check", cwd=tmp_path)
    assert good.returncode == 0
    assert good.stdout.strip() == "f( through? s( f( door_open? s( fetch_key open_door ) ) walk ) )"
