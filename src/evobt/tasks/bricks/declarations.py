"""The preconditions and effects of every brick action, for any tower, as planning rules.

A rule is one case of an action, told apart from its other cases by what it ``needs``
(so that in every state at most one rule of an action applies), and it lists every
condition the action changes in that case:

- ``pick_<b>``, one rule per place ``b`` can stand: it needs an empty hand, ``b`` clear
  and at that place; ``b`` becomes held, and the place it left (the goal spot, or the
  brick below) becomes free; lifting the tower's top brick off the brick below it
  undoes ``tower_done?``;
- ``place_at_goal`` and ``place_on_<x>``, one rule per held brick: it needs the target
  free; the brick stands there, clear, and the hand is empty. Placing the tower's top
  brick on the brick below it finishes the tower in just one case, so that rule is
  split by where the bricks below stand, down to the first one out of place;
- ``put_down``, one rule per held brick: the brick is back on its table spot.

Faults (failed grasps, slips) are not effects: a rule says what an action does when it
works. :data:`~evobt.tasks.bricks.BricksTask` reads its rules from ``planning.toml``,
the same ones :func:`planning_model` makes for its tower.
"""

from __future__ import annotations

from evobt.tasks.bricks.behaviors import (
    GOAL_FREE,
    HAND_EMPTY,
    HOLDING,
    PUT_DOWN,
    TOWER_DONE,
    clear,
    located,
    pick,
    place_on,
)
from evobt.tasks.bricks.world import GOAL, HELD, TABLE, support
from evobt.tasks.planning import ActionRule, PlanningModel


def goal(tower: tuple[str, ...]) -> tuple[str, ...]:
    """The finished tower, bottom first: each brick on its support."""
    return tuple(located(brick, support(tower, brick)) for brick in tower)


def _freed(place: str) -> tuple[str, ...]:
    """What becomes free when a brick leaves ``place``."""
    if place == GOAL:
        return (GOAL_FREE,)
    return () if place == TABLE else (clear(place),)


def _pick_rules(tower: tuple[str, ...]) -> list[ActionRule]:
    rules = []
    for brick in tower:
        for place in (TABLE, GOAL, *(other for other in tower if other != brick)):
            at = located(brick, place)
            undone = (TOWER_DONE,) if brick == tower[-1] and place == support(tower, brick) else ()
            rules.append(ActionRule(
                pick(brick), (HAND_EMPTY, clear(brick), at),
                (located(brick, HELD), HOLDING, *_freed(place)),
                (HAND_EMPTY, clear(brick), at, *undone),
            ))
    return rules


def _below_cases(tower: tuple[str, ...], brick: str) -> list[tuple[tuple[str, ...], bool]]:
    """The cases of where the bricks below ``brick`` in the tower stand, with the tower's top
    brick held: each case's conditions and whether the tower stands up to ``brick``.

    Going down from ``brick``, a case is a brick at one of its wrong places (the table, the
    goal spot, or a brick further down; any other place would be a loop or the gripper)
    with all bricks above it in theirs. The case where all stand comes first."""
    cases: list[tuple[tuple[str, ...], bool]] = []
    standing: tuple[str, ...] = ()
    for index in range(tower.index(brick), -1, -1):
        current = tower[index]
        wrong = (TABLE, *((GOAL,) if index else ()), *tower[:max(index - 1, 0)])
        cases.extend(((*standing, located(current, place)), False) for place in wrong)
        standing = (*standing, located(current, support(tower, current)))
    return [(standing, True), *cases]


def _place_rules(tower: tuple[str, ...]) -> list[ActionRule]:
    rules = []
    for target in (GOAL, *tower):
        free = GOAL_FREE if target == GOAL else clear(target)
        for brick in tower:
            if brick == target:
                continue
            finishing = brick == tower[-1] and target == support(tower, brick)
            cases = _below_cases(tower, target) if finishing and target != GOAL else [((), finishing)]
            for below, done in cases:
                rules.append(ActionRule(
                    place_on(target), (located(brick, HELD), free, *below),
                    (located(brick, target), clear(brick), HAND_EMPTY, *((TOWER_DONE,) if done else ())),
                    (located(brick, HELD), HOLDING, free),
                ))
    return rules


def _put_down_rules(tower: tuple[str, ...]) -> list[ActionRule]:
    return [
        ActionRule(PUT_DOWN, (located(brick, HELD),), (located(brick, TABLE), clear(brick), HAND_EMPTY),
                   (located(brick, HELD), HOLDING))
        for brick in tower
    ]


def planning_model(tower: tuple[str, ...]) -> PlanningModel:
    """Every rule of every action for ``tower``, its goal the finished tower; no facts."""
    return PlanningModel(goal(tower), (*_pick_rules(tower), *_place_rules(tower), *_put_down_rules(tower)))
