"""The public Task API: check_task finds each mistake, load_task refuses bad tasks in one line,
and learn, evaluate and experiment work with a task of the user's own."""

from __future__ import annotations

import json
import math
import random
import subprocess
import sys
import textwrap
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import pytest

import evobt
from evobt.engine import Status
from evobt.errors import EvobtError
from evobt.genome import Vocabulary
from evobt.rng import RandomStream
from evobt.tasks import EpisodeOutcome, Pool, load_task
from evobt.tasks.check import examine_task
from evobt.tasks.registry import check_problems_message

# A small, correct task: open a door (it may stick), then walk through it. It is both
# exec'd here and written as a module for the command line.
DOOR_SOURCE = textwrap.dedent(
    '''
    from evobt.engine import Status
    from evobt.genome import Vocabulary, tree_length
    from evobt.tasks import EpisodeOutcome, Pool, SimulatorTask


    class World:
        def __init__(self, stick, stream):
            self.stick, self.stream = stick, stream
            self.open = self.through = False
            self.steps = 0

        def open_door(self):
            self.steps += 1
            if self.stick and self.stream.random() < self.stick:
                return False
            self.open = True
            return True

        def walk_through(self):
            self.steps += 1
            self.through = self.through or self.open
            return self.through


    class Leaf:
        def __init__(self, answer):
            self.answer = answer

        def initialise(self):
            pass

        def update(self):
            return Status.SUCCESS if self.answer() else Status.FAILURE


    class DoorTask(SimulatorTask):
        name = "door"
        vocabulary = Vocabulary(("door_open?", "through?"), ("open_door", "walk_through"))
        pools = {"all": Pool("all", "every leaf", vocabulary)}
        default_pool = "all"
        fault_levels = {"deterministic": 0.0, "sticky": 0.3}
        default_faults = "sticky"

        def reset(self, stick, stream):
            return World(stick, stream)

        def make_behavior(self, token, world):
            answers = {"door_open?": lambda: world.open, "through?": lambda: world.through,
                       "open_door": world.open_door, "walk_through": world.walk_through}
            return Leaf(answers[token])

        def outcome(self, world, tree, ticks):
            return EpisodeOutcome(100.0 * world.through - tree_length(tree) - world.steps, world.through)


    NOT_A_TASK = 42
    '''
)
_namespace: dict[str, Any] = {}
exec(compile(DOOR_SOURCE, "door_task.py", "exec"), _namespace)
DoorTask = _namespace["DoorTask"]
Leaf = _namespace["Leaf"]
SOLVED = "f( through? s( open_door walk_through ) )"


def problems_of(task: object) -> list[str]:
    found = evobt.check_task(task)
    assert found, "the checker found nothing"
    return found


def one_problem_says(task: object, *fragments: str) -> None:
    found = problems_of(task)
    assert any(all(fragment in problem for fragment in fragments) for problem in found), found
    assert all("\n" not in problem for problem in found)


def plain(task: object, **changes: Any) -> SimpleNamespace:
    """The task's attributes as a plain object (not a SimulatorTask), with some changed or removed."""
    attributes = {name: getattr(task, name) for name in
                  ("name", "vocabulary", "pools", "default_pool", "fault_levels", "default_faults", "score_episode")}
    attributes.update(changes)
    return SimpleNamespace(**{key: value for key, value in attributes.items() if value is not None})


# ----- tasks that pass -----


@pytest.mark.parametrize("spec", ["pickplace", "bricks"])
def test_the_built_in_tasks_pass(spec: str) -> None:
    assert evobt.check_task(load_task(spec)) == []


def test_a_small_correct_task_passes_and_the_global_generator_is_left_as_it_was() -> None:
    random.seed(7)
    expected = random.random()
    random.seed(7)
    assert evobt.check_task(DoorTask()) == []
    assert random.random() == expected


def test_a_plain_protocol_task_passes() -> None:
    assert evobt.check_task(plain(DoorTask())) == []


# ----- attributes, names, pools, levels -----


@pytest.mark.parametrize("missing", ["name", "vocabulary", "pools", "default_pool", "fault_levels", "default_faults",
                                     "score_episode"])
def test_a_missing_attribute_is_named(missing: str) -> None:
    task = plain(DoorTask())
    delattr(task, missing)
    one_problem_says(task, repr(missing) if missing not in ("vocabulary", "score_episode") else missing)


def test_ill_typed_attributes() -> None:
    one_problem_says(plain(DoorTask(), pools=["all"]), "'pools': a mapping")
    one_problem_says(plain(DoorTask(), default_pool=3), "'default_pool', a string")
    one_problem_says(plain(DoorTask(), fault_levels=("deterministic",)), "'fault_levels': a mapping")
    one_problem_says(plain(DoorTask(), vocabulary=("door_open?",)), "'conditions' and 'actions'")
    one_problem_says(plain(DoorTask(), name="my door"), "no spaces")


def test_vocabulary_names() -> None:
    words = SimpleNamespace(conditions=("door_open", "through?"), actions=("walk?", "open door", "through?"))
    task = plain(DoorTask(), vocabulary=words, pools={})
    found = problems_of(task)
    for fragment in ("condition 'door_open' must end with '?'", "action 'walk?' must not end with '?'",
                     "'open door' must be non-empty and have no spaces", "'through?' is used more than once",
                     "not an evobt.genome.Vocabulary"):
        assert any(fragment in problem for problem in found), (fragment, found)


def test_pools_with_unknown_tokens_nothing_or_no_action() -> None:
    vocabulary = DoorTask.vocabulary
    one_problem_says(plain(DoorTask(), pools={"all": Pool("all", "", Vocabulary(("door_shut?",), ("open_door",)))}),
                     "pool 'all' names tokens the vocabulary does not know: 'door_shut?'")
    one_problem_says(plain(DoorTask(), pools={"all": Pool("all", "", Vocabulary((), ()))}), "pool 'all' is empty")
    one_problem_says(plain(DoorTask(), pools={"all": Pool("all", "", vocabulary.restricted(["through?"]))}),
                     "pool 'all' has no actions")
    one_problem_says(plain(DoorTask(), pools={"all": vocabulary}), "not a Pool")
    one_problem_says(plain(DoorTask(), pools={}), "no pools")


def test_defaults_that_do_not_exist() -> None:
    one_problem_says(plain(DoorTask(), default_pool="most"), "default_pool 'most' is not one of the pools (all)")
    one_problem_says(plain(DoorTask(), default_faults="rusty"), "default_faults 'rusty' is not one of the fault levels")


def test_no_fault_levels() -> None:
    one_problem_says(plain(DoorTask(), fault_levels={}, default_faults="sticky"), "no fault levels")


# ----- behaviors -----


class MakeBehaviorFails(DoorTask):
    def make_behavior(self, token, world):
        if token == "through?":
            raise LookupError("no such sensor")
        return super().make_behavior(token, world)


class RunningCondition(DoorTask):
    def make_behavior(self, token, world):
        if token == "door_open?":
            return _Constant(Status.RUNNING)
        return super().make_behavior(token, world)


class _Constant:
    def __init__(self, status: object) -> None:
        self.status = status

    def initialise(self) -> None:
        pass

    def update(self) -> object:
        return self.status


class ActionReturnsABool(DoorTask):
    def make_behavior(self, token, world):
        if token == "open_door":
            return _Constant(True)
        return super().make_behavior(token, world)


class BehaviorWithoutUpdate(DoorTask):
    def make_behavior(self, token, world):
        return object() if token == "walk_through" else super().make_behavior(token, world)


def test_make_behavior_failing_for_a_token() -> None:
    one_problem_says(MakeBehaviorFails(), "make_behavior('through?') raised LookupError: no such sensor")


def test_a_condition_that_returns_running() -> None:
    one_problem_says(RunningCondition(), "condition 'door_open?' returned RUNNING")


def test_an_action_that_returns_something_that_is_not_a_status() -> None:
    one_problem_says(ActionReturnsABool(), "action 'open_door' returned True, not a Status")


def test_a_behavior_without_the_behavior_methods() -> None:
    one_problem_says(BehaviorWithoutUpdate(), "make_behavior('walk_through')", "without initialise() and update()")


# ----- episodes -----


class KeepsStateBetweenEpisodes(DoorTask):
    episodes = 0

    def outcome(self, world, tree, ticks):
        KeepsStateBetweenEpisodes.episodes += 1
        return EpisodeOutcome(float(KeepsStateBetweenEpisodes.episodes), world.through)


class UsesTheGlobalGenerator(DoorTask):
    def reset(self, stick, stream):
        world = super().reset(stick, stream)
        world.stream = random
        return world


class IgnoresItsStream(DoorTask):
    def reset(self, stick, stream):
        return super().reset(stick, RandomStream(42))


class NotANumber(DoorTask):
    def outcome(self, world, tree, ticks):
        return EpisodeOutcome(math.nan, world.through)


class TextFitness(DoorTask):
    def outcome(self, world, tree, ticks):
        return EpisodeOutcome("high", world.through)  # type: ignore[arg-type]


class CompletedIsANumber(DoorTask):
    def outcome(self, world, tree, ticks):
        return EpisodeOutcome(1.0, 1)  # type: ignore[arg-type]


class ReturnsATuple(DoorTask):
    def score_episode(self, tree, faults, stream):
        return (1.0, True)


def test_a_simulator_that_keeps_state_between_episodes_is_not_reproducible() -> None:
    one_problem_says(KeepsStateBetweenEpisodes(), "is not reproducible")


def test_a_simulator_that_draws_from_the_global_generator() -> None:
    one_problem_says(UsesTheGlobalGenerator(), "level 'sticky'", "global random generator")


def test_a_simulator_that_ignores_its_stream_at_a_noisy_level_gets_a_note() -> None:
    """The checker cannot tell it from a task whose trees never get where it draws: a note, not a refusal."""
    found = examine_task(IgnoresItsStream())
    assert found.problems == []
    assert len(found.notes) == 1 and "level 'sticky' is said to be noisy" in found.notes[0]
    assert "never drew from the stream they were given" in found.notes[0]


def test_fitness_and_completed_types() -> None:
    one_problem_says(NotANumber(), "fitness nan, which is not a finite number")
    one_problem_says(TextFitness(), "fitness 'high', which is not a number")
    one_problem_says(CompletedIsANumber(), "completed 1, which is not a bool")
    one_problem_says(ReturnsATuple(), "returned a tuple, not an EpisodeOutcome")


def test_score_episode_raising() -> None:
    def score(tree, faults, stream):
        raise RuntimeError("simulator crashed")

    one_problem_says(plain(DoorTask(), score_episode=score), "score_episode raised RuntimeError: simulator crashed")


def test_a_property_that_raises_is_reported_not_raised() -> None:
    class Fragile(DoorTask):
        @property
        def pools(self):
            raise OSError("pools file missing")

    one_problem_says(Fragile(), "checking the task raised OSError: pools file missing")


def test_the_load_error_shows_the_first_problems_and_a_count() -> None:
    message = check_problems_message("m:T", ["one", "two", "three", "four", "five"])
    assert message == "task 'm:T' failed its check (5 problems): one; two; three; and 2 more"
    assert check_problems_message("m:T", ["one"]) == "task 'm:T' failed its check (1 problem): one"


# ----- the Python API with a task of one's own -----


def test_evaluate_a_task_object() -> None:
    task = DoorTask()
    result = evobt.evaluate(SOLVED, task=task, faults="deterministic", episodes=5)
    assert result.completed_fraction == 1.0 and result.fitness_mean == 100.0 - 5 - 2
    noisy = evobt.evaluate(SOLVED, task=task, episodes=200, seed=1)
    assert noisy.completed_fraction > 0.9 and noisy.fitness_std > 0
    assert noisy.fitness == [task.score_episode(noisy.tree, "sticky", RandomStream.for_episode(1, k)).fitness
                             for k in range(200)]
    with pytest.raises(EvobtError, match="unknown fault level 'stoch3' of task door"):
        evobt.evaluate(SOLVED, task=task, faults="stoch3")
    with pytest.raises(EvobtError, match="scenario and delta go to a task made by name"):
        evobt.evaluate(SOLVED, task=task, scenario=2)


# ----- the command line -----


def evobt_cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "evobt", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=300, check=False)


def assert_user_error(result: subprocess.CompletedProcess[str], *fragments: str) -> None:
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.fixture(scope="module")
def user_folder(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("user")
    (folder / "door_task.py").write_text(DOOR_SOURCE, encoding="utf-8")
    (folder / "broken_task.py").write_text(
        DOOR_SOURCE + "\n\nclass Broken(DoorTask):\n    default_pool = 'most'\n    fault_levels = {}\n",
        encoding="utf-8",
    )
    (folder / "raising_task.py").write_text("raise RuntimeError('no robot attached')\n", encoding="utf-8")
    return folder


def test_learn_a_user_task_on_the_command_line(user_folder: Path) -> None:
    result = evobt_cli("learn", "--task", "door_task:DoorTask", "--generations", "20", "--population", "8",
                       "--out", "door-run", "--quiet", cwd=user_folder)
    assert result.returncode == 0, result.stderr
    final = json.loads((user_folder / "door-run" / "final.json").read_text())
    assert final["success_rate"] > 0.9
    assert "task = \"door_task:DoorTask\"" in (user_folder / "door-run" / "config.toml").read_text()


def test_evaluate_a_user_task_on_the_command_line(user_folder: Path) -> None:
    result = evobt_cli("evaluate", "--task", "door_task:DoorTask", SOLVED, "--faults", "deterministic", "--json",
                       "--check", "--pool", "all", cwd=user_folder)
    assert result.returncode == 0, result.stderr
    summary = json.loads(result.stdout)
    assert summary["completed_fraction"] == 1.0 and summary["fitness_mean"] == 93.0
    assert_user_error(evobt_cli("evaluate", "--task", "door_task:DoorTask", "f( open_dor )", cwd=user_folder),
                      "'open_dor' is not in the vocabulary; did you mean 'open_door'?")
    assert_user_error(evobt_cli("evaluate", "--task", "door_task:DoorTask", SOLVED, "--faults", "stoch3",
                                cwd=user_folder), "unknown fault level 'stoch3' of task door")
    assert_user_error(evobt_cli("evaluate", "--task", "door_task:DoorTask", SOLVED, "--delta", "1",
                                cwd=user_folder), "takes no delta")


def test_experiment_faults_compares_every_level_of_a_user_task(user_folder: Path) -> None:
    result = evobt_cli("experiment", "faults", "--task", "door_task:DoorTask", "--runs", "1", "--generations", "3",
                       "--final-episodes", "5", "--jobs", "1", "--quiet", "--out", "door-exp", cwd=user_folder)
    assert result.returncode == 0, result.stderr
    summary = (user_folder / "door-exp" / "summary.md").read_text()
    assert "| deterministic | 1/1 |" in summary and "| sticky | 1/1 |" in summary
    assert "the task sets no fitness_threshold" in summary
    assert json.loads((user_folder / "door-exp" / "experiment.json").read_text())["task"] == "door_task:DoorTask"
    assert_user_error(evobt_cli("experiment", "noise", "--task", "door_task:DoorTask", cwd=user_folder),
                      "pickplace task only")


@pytest.mark.parametrize("command", [["learn", "--generations", "2"], ["evaluate", "f( open_door )"],
                                     ["experiment", "faults", "--runs", "1", "--generations", "2"]])
@pytest.mark.parametrize(
    ("spec", "fragment"),
    [
        ("door_task", "a task is named 'package.module:NAME', not 'door_task'"),
        ("no_such_module:Task", "cannot import task module 'no_such_module'"),
        ("raising_task:Task", "task module 'raising_task' failed on import: RuntimeError: no robot attached"),
        ("door_task:Nope", "task module 'door_task' has no 'Nope'"),
        ("door_task:NOT_A_TASK", "'door_task:NOT_A_TASK' is not a task"),
        ("door_task:World", "making task 'door_task:World' failed: TypeError"),
        ("broken_task:Broken", "task 'broken_task:Broken' failed its check (3 problems): default_pool 'most'"),
    ],
    ids=["no-colon", "missing-module", "module-raises", "attribute-missing", "not-a-task", "constructor-fails",
         "fails-its-check"],
)
def test_bad_task_specs_are_one_line_errors(user_folder: Path, command: list[str], spec: str, fragment: str) -> None:
    assert_user_error(evobt_cli(*command, "--task", spec, cwd=user_folder), fragment)
