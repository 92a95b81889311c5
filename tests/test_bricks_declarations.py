"""The planning declarations of the brick tasks say what the world does: in every state of
the world, for every action, the one rule that applies predicts every condition after it,
and no rule applies where the world refuses the action."""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Iterator
from pathlib import Path

import pytest

import evobt
from evobt.engine import Status
from evobt.rng import RandomStream
from evobt.tasks import PlanningModel, planning_model_from_toml
from evobt.tasks.bricks import BricksTask, ClutteredBricksTask
from evobt.tasks.bricks.declarations import planning_model
from evobt.tasks.bricks.world import GOAL, HELD, TABLE, BrickFaults, BrickWorld

PLANNING_FILE = Path(evobt.__file__).parent / "tasks" / "bricks" / "planning.toml"

TASKS = [BricksTask(), ClutteredBricksTask()]


def states(tower: tuple[str, ...]) -> Iterator[dict[str, str]]:
    """Every state the bricks can be in: at most one held, one on the goal spot, one on a
    brick, nothing on a held brick, no loops."""
    for places in itertools.product((TABLE, GOAL, HELD, *tower), repeat=len(tower)):
        where = dict(zip(tower, places, strict=True))
        below = [place for place in places if place in tower]
        if places.count(HELD) > 1 or places.count(GOAL) > 1 or len(below) != len(set(below)):
            continue
        if any(where[brick] == brick or where.get(where[brick]) == HELD for brick in tower):
            continue
        if all(_grounded(where, brick) for brick in tower):
            yield where


def _grounded(where: dict[str, str], brick: str) -> bool:
    seen = set()
    while where[brick] in where:
        if brick in seen:
            return False
        seen.add(brick)
        brick = where[brick]
    return True


def mismatches(task: BricksTask, model: PlanningModel) -> list[str]:
    """Where the model and the world disagree, one line each; rules that never apply too."""
    vocabulary = task.vocabulary
    found: list[str] = []
    used: set[int] = set()
    for start in states(task.tower):
        def conditions(world: BrickWorld) -> dict[str, bool]:
            return {name: task.make_behavior(name, world).update() == Status.SUCCESS
                    for name in vocabulary.conditions}

        before = conditions(BrickWorld(BrickFaults(), RandomStream(0), task.tower, dict(start)))
        for action in vocabulary.actions:
            world = BrickWorld(BrickFaults(), RandomStream(0), task.tower, dict(start))
            leaf = task.make_behavior(action, world)
            leaf.initialise()
            leaf.update()
            worked = leaf.update() == Status.SUCCESS
            applying = [number for number, rule in enumerate(model.rules)
                        if rule.action == action and all(before[name] for name in rule.needs)]
            used.update(applying)
            if not worked:
                if applying:
                    found.append(f"{action} in {start}: refused, yet rule {applying[0] + 1} applies")
                continue
            if len(applying) != 1:
                found.append(f"{action} in {start}: {len(applying)} rules apply")
                continue
            rule = model.rules[applying[0]]
            predicted = {**before, **dict.fromkeys(rule.makes_true, True), **dict.fromkeys(rule.makes_false, False)}
            after = conditions(world)
            wrong = sorted(name for name in after if after[name] != predicted[name])
            if wrong:
                found.append(f"{action} in {start}: rule {applying[0] + 1} is wrong about {', '.join(wrong)}")
    found.extend(f"rule {number + 1} never applies" for number in range(len(model.rules)) if number not in used)
    return found


@pytest.mark.parametrize("task", TASKS, ids=lambda task: task.name)
def test_the_declarations_say_every_effect_of_every_action_in_every_state(task: BricksTask) -> None:
    assert task.planning_model.goal == tuple(f"{brick}_{'at_goal' if not index else 'on_' + task.tower[index - 1]}?"
                                             for index, brick in enumerate(task.tower))
    assert mismatches(task, task.planning_model) == []
    assert evobt.check_task(task) == []


def test_the_state_enumeration_is_complete() -> None:
    """Bricks stand in stacks, the bottom one of each on the table or (one stack) the goal
    spot, and at most one more is held: with f(n) = sum over k of Lah(n, k) * (k + 1) ways
    to stack n bricks, there are f(n) + n * f(n - 1) states (f: 1, 2, 7, 34, 209)."""
    counts = [sum(1 for _ in states(tower)) for tower in (("a",), ("a", "b"), ("a", "b", "c"), ("a", "b", "c", "d"))]
    assert counts == [2 + 1, 7 + 2 * 2, 34 + 3 * 7, 209 + 4 * 34]


def test_the_bricks_planning_file_holds_the_generic_rules() -> None:
    task = BricksTask()
    assert task.planning_model == planning_model(task.tower)
    assert task.planning_model.goal == ("blue_at_goal?", "green_on_blue?", "red_on_green?")
    assert ClutteredBricksTask().planning_model == planning_model(("blue", "green", "red", "yellow"))


def test_a_rule_that_leaves_out_an_effect_is_found() -> None:
    task = BricksTask()
    rules = list(task.planning_model.rules)
    at_goal = next(number for number, rule in enumerate(rules)
                   if rule.action == "pick_blue" and "blue_at_goal?" in rule.needs)
    rules[at_goal] = dataclasses.replace(rules[at_goal], makes_true=("holding_blue?", "holding?"))
    found = mismatches(task, dataclasses.replace(task.planning_model, rules=tuple(rules)))
    assert found and all("is wrong about goal_free?" in line for line in found), found


def test_a_broken_planning_file_gives_the_expected_problems() -> None:
    text = PLANNING_FILE.read_text(encoding="utf-8")
    broken = (text.replace('action = "place_at_goal"', 'action = "place_at_gaol"')
              .replace('needs = ["holding_blue?"]', 'needs = ["holding_bleu?"]'))
    model = planning_model_from_toml(broken, "broken planning.toml")
    task = BricksTask()
    task.planning_model = dataclasses.replace(model, rules=tuple(rule for rule in model.rules
                                                                 if rule.needs != ("holding_red?",)))
    assert evobt.check_task(task) == [
        *(f"planning rule {number} (place_at_gaol): 'place_at_gaol' is not an action of the vocabulary"
          for number in (13, 14, 15)),
        "planning rule 25 (put_down): needs names 'holding_bleu?', neither a condition nor a declared fact",
    ]
