"""``--task mujoco``: the physics simulator as a task of the Task API.

Its episodes draw only from their stream (the same for trees that act alike, in a fresh
process, after pickling), its fitness is the paper's read from the physics, and the
CLI, the configuration and the Python API give it a scenario.
"""

from __future__ import annotations

import json
import os
import pickle
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
pytest.importorskip("mujoco")

import evobt  # noqa: E402
from evobt.cli import main  # noqa: E402
from evobt.errors import EvobtError  # noqa: E402
from evobt.genome.forms import read_tree, tree_to_text  # noqa: E402
from evobt.gp.config import make_config  # noqa: E402
from evobt.learn import last_population  # noqa: E402
from evobt.rng import RandomStream  # noqa: E402
from evobt.sims.mujoco.episode import play_mujoco  # noqa: E402
from evobt.sims.mujoco.fitness import episode_cost  # noqa: E402
from evobt.sims.mujoco.task import MujocoTask  # noqa: E402
from evobt.tasks import check_task, load_task  # noqa: E402
from evobt.tasks.pickplace.behaviors import VOCABULARY  # noqa: E402

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
FIG1_WITH_SPARE = FIG1[: -len(")")] + "move_spawn )"
"""Fig. 1 with a third child of the root Fallback, ticked only once the Sequence fails."""
SWEEP_ONLY = "s( localise up )"
STOCH3 = MujocoTask.fault_levels["stoch3"]
LOST_EPISODE, CLEAN_EPISODE, GLARE_EPISODE = 0, 1, 10
"""Seed 0 at stoch3: in episode 0 Fig. 1's first move gets lost, in episode 1 nothing fails,
in episode 10 the first action's fault draw is below 0.2, so a first localise meets glare."""


def tree(text: str):
    return read_tree(text, VOCABULARY)


def trace(text: str, k: int) -> tuple[list[tuple[str, float, tuple[float, ...]]], float]:
    """Each action's end (label, simulated time, true base pose) of episode k at stoch3, and its fitness."""
    events: list[tuple[str, float, tuple[float, ...]]] = []
    observer = lambda w, label: events.append((label, w.time, w.robot.pose()))  # noqa: E731
    w, _ = play_mujoco(tree(text), [0], STOCH3, RandomStream.for_episode(0, k), observer)
    return events, -episode_cost(w, len([t for t in tree(text) if t != ")"]), 0.0)


def test_named_mujoco_with_the_modelled_levels_and_a_scenario() -> None:
    task = load_task("mujoco", scenario=3, delta=150.0)
    assert isinstance(task, MujocoTask) and (task.scenario, task.delta) == (3, 150.0)
    assert list(task.fault_levels) == ["deterministic", "stoch1", "stoch2", "stoch3", "stoch4"]
    assert task.default_pool == "scenario3" and task.pool_for("deterministic") == "scenario3"
    with pytest.raises(EvobtError, match="scenario must be 1, 2 or 3, not 4"):
        load_task("mujoco", scenario=4)
    with pytest.raises(EvobtError, match="task 'bricks' takes no scenario"):
        load_task("bricks", scenario=2)


def test_check_task_passes() -> None:
    assert check_task(load_task("mujoco")) == []


def test_episode_k_is_the_same_for_trees_that_act_alike() -> None:
    """Both trees see the same physics, faults and noise up to the first failure, after which
    the spare child may start; in an episode without failures they differ by its length only."""
    lost_plain, _ = trace(FIG1, LOST_EPISODE)
    lost_spare, _ = trace(FIG1_WITH_SPARE, LOST_EPISODE)
    first_failure = next(i for i, (label, _, _) in enumerate(lost_plain) if label.endswith("failed"))
    assert lost_plain[first_failure][0] == "move_pick0: failed"
    assert lost_spare[: first_failure + 1] == lost_plain[: first_failure + 1]
    clean_plain, plain_fitness = trace(FIG1, CLEAN_EPISODE)
    clean_spare, spare_fitness = trace(FIG1_WITH_SPARE, CLEAN_EPISODE)
    assert clean_spare == clean_plain and clean_plain[-1][0] == "done"
    assert plain_fitness - spare_fitness == pytest.approx(0.5, abs=1e-9)


def test_an_episode_is_the_same_in_a_fresh_process() -> None:
    here = MujocoTask().score_episode(tree(SWEEP_ONLY), "stoch3", RandomStream.for_episode(7, 3))
    code = (
        "from evobt.sims.mujoco.task import MujocoTask; from evobt.rng import RandomStream; "
        f"o = MujocoTask().score_episode({tuple(SWEEP_ONLY.split())!r}, 'stoch3', RandomStream.for_episode(7, 3)); "
        "print(repr((o.fitness, o.completed, o.time, o.ticks)))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == repr((here.fitness, here.completed, here.time, here.ticks))


def test_a_pickled_task_plays_the_same_episodes_and_delta_weighs_injected_faults() -> None:
    """In episode 10 of seed 0 at stoch3 glare blinds the sweep (probability 0.2): delta 150 costs 30 points."""
    task = MujocoTask(1, 150.0)
    copy = pickle.loads(pickle.dumps(task))
    assert (copy.scenario, copy.delta) == (1, 150.0)
    sweep = tree(SWEEP_ONLY)
    weighed = task.score_episode(sweep, "stoch3", RandomStream.for_episode(0, GLARE_EPISODE))
    assert copy.score_episode(sweep, "stoch3", RandomStream.for_episode(0, GLARE_EPISODE)) == weighed
    unweighed = MujocoTask(1, 0.0).score_episode(sweep, "stoch3", RandomStream.for_episode(0, GLARE_EPISODE))
    assert unweighed.fitness - weighed.fitness == pytest.approx(150 * 0.2)


def test_fitness_compares_with_the_state_machine() -> None:
    """The paper's terms read from the physics: a solution scores near the state machine's -15,
    a tree that only localises near its -787 (cube far from the goal, not completed)."""
    physics = evobt.evaluate(FIG1, task="mujoco", faults="deterministic", episodes=1)
    machine = evobt.evaluate(FIG1, faults="deterministic", episodes=1)
    assert physics.completed == [True] and abs(physics.fitness_mean - machine.fitness_mean) < 3.0
    physics = evobt.evaluate(SWEEP_ONLY, task="mujoco", faults="deterministic", episodes=1)
    machine = evobt.evaluate(SWEEP_ONLY, faults="deterministic", episodes=1)
    assert physics.completed == [False] and abs(physics.fitness_mean / machine.fitness_mean - 1.0) < 0.05


def test_evaluate_cli_gives_mujoco_its_scenario(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", "--task", "mujoco", "--scenario", "2", "--faults", "deterministic",
                 "--episodes", "1", "--json", SWEEP_ONLY]) == 0
    summary = json.loads(capsys.readouterr().out)
    expected = MujocoTask(2).score_episode(tree(SWEEP_ONLY), "deterministic", RandomStream.for_episode(0, 0))
    assert summary["fitness_mean"] == expected.fitness and summary["completed_fraction"] == 0.0


def test_a_configuration_gives_mujoco_its_scenario() -> None:
    config = make_config({"task": "mujoco", "scenario": 3, "faults": "stoch3", "preset": "paper"})
    task = config.load_task()
    assert isinstance(task, MujocoTask) and task.scenario == 3 and config.pool == "scenario3"
    with pytest.raises(EvobtError, match="task 'bricks' takes no scenario"):
        make_config({"task": "bricks", "scenario": 2})


def test_learn_in_mujoco_from_a_state_machine_run(tmp_path: Path) -> None:
    machine = tmp_path / "machine"
    assert main(["learn", "--preset", "paper", "--faults", "deterministic", "--population", "4",
                 "--generations", "2", "--out", str(machine), "--quiet"]) == 0
    settings = tmp_path / "mujoco.toml"
    settings.write_text('task = "mujoco"\npreset = "paper"\nfaults = "deterministic"\npopulation = 4\n'
                        "generations = 1\nfinal_episodes = 1\n")
    physics = tmp_path / "physics"
    assert main(["learn", "--config", str(settings), "--init", str(machine), "--out", str(physics), "--quiet"]) == 0
    config = tomllib.loads((physics / "config.toml").read_text())
    assert config["task"] == "mujoco"
    assert config["initial_trees"] == [tree_to_text(t) for t in last_population(machine)]
    final = json.loads((physics / "final.json").read_text())
    assert final["episodes"] == 1 and len(final["success_ci95"]) == 2


def test_the_documented_configuration_for_learning_in_mujoco_is_a_valid_mujoco_run() -> None:
    from evobt.gp.config import load_config_file

    path = Path(__file__).parent.parent / "docs" / "examples" / "mujoco-learn.toml"
    config = make_config(load_config_file(path))
    assert (config.task, config.scenario, config.faults, config.search) == ("mujoco", 1, "stoch3", "racing")
    assert config.population == 8 and config.final_episodes == 20 and config.race_max == 10
