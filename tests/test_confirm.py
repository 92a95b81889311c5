"""Confirmation in a detailed simulator (``confirm_in``): the final candidates played there
too, the first that holds reported, a repair when none does, and what final.json records.

The detailed simulator here is a task of the tests' own, the paper's task where a tree
with two ``localise`` leaves never completes (as a second turn of the base sweeps the
cubes off the goal in MuJoCo); MuJoCo itself is confirmed in in ``test_mujoco_task.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.gp.config import make_config
from evobt.gp.structure import StructureChecker
from evobt.learn import learn
from evobt.learn.confirm import confirm_in_detail, levels_checked
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome
from evobt.tasks.pickplace.task import PickPlaceTask
from support import run_cli

FIG1_TEXT = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
FIG1 = tuple(FIG1_TEXT.split())
TWICE = FIG1[:3] + ("localise",) + FIG1[3:]


class Sweeping:
    """The paper's task (scenario 1), where a second ``localise`` spoils every episode."""

    name = "sweeping"

    def __init__(self) -> None:
        self.machine = PickPlaceTask(1)
        self.vocabulary = self.machine.vocabulary
        self.pools = self.machine.pools
        self.default_pool = self.machine.default_pool
        self.fault_levels = self.machine.fault_levels
        self.default_faults = self.machine.default_faults

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        if list(tree).count("localise") > 1:
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class Hopeless(Sweeping):
    """Where no tree completes an episode: only a tree that completes nothing in the state
    machine either would be as good here as there."""

    name = "hopeless"

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)


def confirming(**values: object):
    config = make_config({"faults": "stoch3", "confirm_in": "test_confirm:Sweeping", "confirm_in_episodes": 10,
                          "workers": 1, **values})
    task = config.load_task()
    vocabulary = task.pools[config.pool].vocabulary
    return config, task, StructureChecker(vocabulary.conditions, vocabulary.actions)


def test_the_first_candidate_that_holds_is_chosen() -> None:
    config, task, checker = confirming()
    result = confirm_in_detail(config, task, [TWICE, FIG1], checker)
    assert result.holds and not result.repaired and result.chosen.tree == FIG1
    assert [checked.tree for checked in result.tried] == [TWICE, FIG1]
    assert result.levels == ("deterministic", "stoch3")
    first, second = result.tried
    assert first.detailed["stoch3"].rate == 0.0 and not first.holds(config.confirm_in_slack)
    assert second.detailed["deterministic"].rate == 1.0 and second.machine["deterministic"].episodes == 1000
    assert result.detailed_episodes == 2 * 2 * 10


def test_when_no_candidate_holds_a_neighbour_that_does_repairs_it() -> None:
    config, task, checker = confirming()
    result = confirm_in_detail(config, task, [TWICE], checker)
    assert result.holds and result.repaired and list(result.chosen.tree).count("localise") == 1
    record = result.as_dict(config.confirm_in_slack)
    assert record["tried"][0]["holds"] is False and record["chosen"]["holds"] is True


def test_a_repair_that_breaks_the_tree_in_the_state_machine_does_not_hold() -> None:
    config, task, checker = confirming(confirm_in="test_confirm:Hopeless")
    result = confirm_in_detail(config, task, [FIG1], checker)
    broken = [checked for checked in result.tried[1:] if checked.machine["stoch3"].rate <= 0.1]
    assert broken and all(checked.holds(config.confirm_in_slack) for checked in broken)  # as good there as here
    assert not result.holds and not result.repaired and result.chosen.tree == FIG1
    assert len(result.tried) == 1 + 2 * 4


def test_a_run_reports_the_tree_that_holds_and_final_json_records_both_simulators(tmp_path: Path) -> None:
    values = {"faults": "deterministic", "generations": 40, "seed": 4, "confirm_in": "test_confirm:Sweeping",
              "confirm_in_episodes": 4, "workers": 1}
    learn(make_config(values), tmp_path / "run", quiet=True)
    final = json.loads((tmp_path / "run" / "final.json").read_text())
    best = json.loads((tmp_path / "run" / "best.json").read_text())
    assert final["confirmed_in"]["task"] == "test_confirm:Sweeping" and final["confirmed_in"]["holds"]
    assert set(final["confirmed_in"]["levels"]) == {"deterministic"}
    level = final["confirmed_in"]["levels"]["deterministic"]
    assert level["detailed"]["episodes"] == 4 and level["state_machine"]["success_rate"] == 1.0
    assert best["text"].split().count("localise") <= 1 and best["final_choice"]["confirmed_in"]["holds"]


def test_levels_are_the_run_s_and_none_where_nothing_fails() -> None:
    config, task, _ = confirming()
    assert levels_checked(config, task, Sweeping()) == ("deterministic", "stoch3")
    config, task, _ = confirming(faults="deterministic")
    assert levels_checked(config, task, Sweeping()) == ("deterministic",)


def test_a_detailed_task_that_cannot_play_the_run_s_trees_is_one_line(tmp_path: Path) -> None:
    code, err = run_cli("learn", "--confirm", "bricks", "--out", str(tmp_path / "x"), "--quiet")
    assert code == 2 and "task 'bricks' cannot play the leaves" in err and len(err.splitlines()) == 1
    with pytest.raises(EvobtError, match="confirm_in_slack=1.5 is outside"):
        make_config({"confirm_in": "mujoco", "confirm_in_slack": 1.5})
