"""check_task refuses only what is wrong: a rule may need what only the world makes true,
and a noisy level whose random trees never reach a draw is tried with deeper trees."""

from __future__ import annotations

import dataclasses

import evobt
from checked_tasks import FloorCupTask, VaultTask
from evobt.rng import RandomStream
from evobt.tasks import ActionRule
from evobt.tasks.check import REPRODUCIBILITY_TREES, STREAMS, TREE_SEED, deep_trees, examine_task, random_trees


def outcomes(task, tree, level: str) -> set[tuple[float, bool]]:
    return {(outcome.fitness, outcome.completed)
            for outcome in (task.score_episode(tree, level, RandomStream.for_episode(TREE_SEED, k))
                            for k in range(1, 2 + STREAMS))}


def test_a_need_only_the_world_makes_true_is_a_note_not_a_problem() -> None:
    found = examine_task(FloorCupTask())
    assert found.problems == [] and evobt.check_task(FloorCupTask()) == []
    assert [note.split(",")[0] for note in found.notes] == [
        "planning: no action makes 'cup_on_table?' true", "planning: no action makes 'cup_on_floor?' true"]


def test_a_goal_or_a_fact_no_rule_makes_true_is_still_refused() -> None:
    model = FloorCupTask.planning_model
    no_place = dataclasses.replace(model, rules=model.rules[:2])
    dead_fact = dataclasses.replace(model, facts=("steady",), rules=(
        *model.rules, ActionRule("grasp", needs=("steady",), makes_true=("holding?",))))
    for broken, problem in ((no_place, "planning: no action makes goal 'cup_on_shelf?' true"),
                            (dead_fact, "planning: no action makes fact 'steady' true")):
        task = FloorCupTask()
        task.planning_model = broken
        found = examine_task(task)
        assert any(line.startswith(problem) for line in found.problems), found
        assert found.notes == [], "notes wait until the model is sound"


def test_a_noisy_level_whose_random_trees_never_draw_is_tried_with_deeper_trees() -> None:
    task = VaultTask()
    leaves = task.pools["all"].leaves
    assert all(len(outcomes(task, tree, "jammy")) == 1 for tree in random_trees(leaves, REPRODUCIBILITY_TREES))
    deep = deep_trees(leaves, task.vocabulary)
    assert deep[0] == ("s(", "dial_1", "dial_2", "dial_3", "dial_4", "open_vault", "knock", "wait", ")")
    assert any(len(outcomes(task, tree, "jammy")) > 1 for tree in deep)
    assert examine_task(task) == examine_task(VaultTask()) and examine_task(task).problems == []
    assert examine_task(task).notes == []


def test_a_level_where_even_deeper_trees_never_draw_gets_a_note() -> None:
    class LockedVault(VaultTask):
        def make_behavior(self, token, vault):
            return super().make_behavior("wait" if token.startswith("dial") else token, vault)

    found = examine_task(LockedVault())
    assert found.problems == [] and len(found.notes) == 1
    assert found.notes[0].startswith("level 'jammy' is said to be noisy, yet 24 trees never drew")


def test_a_task_that_breaks_reproducibility_is_still_refused_beside_its_notes() -> None:
    class Forgetful(FloorCupTask):
        drawn = 0

        def outcome(self, cup, tree, ticks):
            Forgetful.drawn += 1
            return dataclasses.replace(super().outcome(cup, tree, ticks), fitness=float(Forgetful.drawn))

    found = examine_task(Forgetful())
    assert any("is not reproducible" in problem for problem in found.problems)
