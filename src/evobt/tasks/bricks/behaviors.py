"""The leaves of a brick task, named for the bricks of its tower and bound to a :class:`BrickWorld`.

Conditions read the world afresh at every tick: where a brick is (``<brick>_at_goal?``,
``<top>_on_<bottom>?``, ``<brick>_on_table?``, ``holding_<brick>?``), whether a brick is
clear (``<brick>_clear?``), the hand (``holding?``, ``hand_empty?``), the goal spot
(``goal_free?``) and the whole tower (``tower_done?``).

Actions take two ticks, like the paper's: ticked while not RUNNING, an action first
forgets its last result if its *reset rule* holds; with nothing remembered it starts
(RUNNING), on the next tick it performs its transition and remembers the result, and
after that it repeats the result without acting until its reset rule forgets it. The
reset rules:

- ``pick_<brick>``: that brick is not held (so a failed grasp is retried, and so is a
  brick that was put somewhere and must be picked again);
- ``place_at_goal``, ``place_on_<brick>``, ``put_down``: some brick is held.

An action that repeats an old success does not act; that is why a tree needs
conditions to know which step of the tower it is at. And a pick forgets its success as
soon as its brick is put down, so an unguarded ``s( pick_x put_down )`` picks ``x``
again every time it is ticked anew: clearing a brick out of the way takes a guard that
the put-down makes true, ``f( x_on_table? s( pick_x put_down ) )``.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from evobt.engine.leaves import Condition, TwoTickAction
from evobt.genome.tokens import Vocabulary
from evobt.tasks.bricks.world import GOAL, HELD, TABLE, BrickWorld

TOWER_DONE, HOLDING, HAND_EMPTY, GOAL_FREE = "tower_done?", "holding?", "hand_empty?", "goal_free?"
PUT_DOWN = "put_down"


def located(brick: str, place: str) -> str:
    """The condition that ``brick`` is at ``place`` (the goal, the table, held, or on a brick)."""
    if place == GOAL:
        return f"{brick}_at_goal?"
    if place == TABLE:
        return f"{brick}_on_table?"
    if place == HELD:
        return f"holding_{brick}?"
    return f"{brick}_on_{place}?"


def clear(brick: str) -> str:
    return f"{brick}_clear?"


def pick(brick: str) -> str:
    return f"pick_{brick}"


def place_on(target: str) -> str:
    """The action that places the held brick at ``target`` (the goal or a brick)."""
    return "place_at_goal" if target == GOAL else f"place_on_{target}"


class BrickLeaves:
    """Every leaf of a brick task over the bricks of ``tower``, and a behavior for each.

    Its conditions, in order: ``tower_done?``, ``holding?``, ``<brick>_at_goal?``,
    ``<top>_on_<bottom>?``, ``holding_<brick>?``, ``hand_empty?``, ``<brick>_clear?``,
    ``goal_free?``, ``<brick>_on_table?``; its actions: ``pick_<brick>``,
    ``place_at_goal``, ``place_on_<brick>``, ``put_down``. The conditions that planning
    declarations need (from ``holding_<brick>?`` on) come after those of the tower itself.
    """

    def __init__(self, tower: tuple[str, ...]) -> None:
        at_goal = [(brick, GOAL) for brick in tower]
        on_bricks = [(top, bottom) for top in tower for bottom in tower if top != bottom]
        held = [(brick, HELD) for brick in tower]
        on_table = [(brick, TABLE) for brick in tower]
        self.places = {located(brick, place): (brick, place) for brick, place in at_goal + on_bricks + held + on_table}
        self.clear = {clear(brick): brick for brick in tower}
        self.pick = {pick(brick): brick for brick in tower}
        self.place = {place_on(target): target for target in (GOAL, *tower)}
        conditions = (
            TOWER_DONE, HOLDING, *(located(*spot) for spot in at_goal + on_bricks + held),
            HAND_EMPTY, *self.clear, GOAL_FREE, *(located(*spot) for spot in on_table),
        )
        self.vocabulary = Vocabulary(conditions, (*self.pick, *self.place, PUT_DOWN))

        self._makers = self._behavior_makers()

    def _behavior_makers(self) -> dict[str, Callable[[BrickWorld], Condition | TwoTickAction]]:
        """How to make each leaf's behavior for a world, found once per task (not once per
        leaf of every episode); module functions and partials, so that the task pickles."""
        makers: dict[str, Callable[[BrickWorld], Condition | TwoTickAction]] = {
            TOWER_DONE: _tower_done, HOLDING: _holding, HAND_EMPTY: _hand_empty, GOAL_FREE: _goal_free,
            PUT_DOWN: _put_down,
        }
        for token, (brick, place) in self.places.items():
            makers[token] = partial(_located, brick, place)
        for token, brick in self.clear.items():
            makers[token] = partial(_clear, brick)
        for token, brick in self.pick.items():
            makers[token] = partial(_pick, brick)
        for token, target in self.place.items():
            makers[token] = partial(_place, target)
        return makers

    def make_behavior(self, token: str, world: BrickWorld) -> Condition | TwoTickAction:
        """A fresh behavior for one leaf of the vocabulary (others are a KeyError)."""
        return self._makers[token](world)


def _tower_done(world: BrickWorld) -> Condition:
    return Condition(world.tower_done)


def _holding(world: BrickWorld) -> Condition:
    return Condition(world.holding)


def _hand_empty(world: BrickWorld) -> Condition:
    return Condition(world.hand_empty)


def _goal_free(world: BrickWorld) -> Condition:
    return Condition(world.goal_free)


def _located(brick: str, place: str, world: BrickWorld) -> Condition:
    where = world.where
    return Condition(lambda: where[brick] == place)


def _clear(brick: str, world: BrickWorld) -> Condition:
    return Condition(lambda: world.clear(brick))


def _pick(brick: str, world: BrickWorld) -> TwoTickAction:
    """Its reset rule: the brick is not held."""
    where = world.where
    return TwoTickAction(lambda: where[brick] != HELD, lambda: world.pick(brick))


def _place(target: str, world: BrickWorld) -> TwoTickAction:
    """Its reset rule: some brick is held."""
    return TwoTickAction(world.holding, lambda: world.place(target))


def _put_down(world: BrickWorld) -> TwoTickAction:
    """Its reset rule: some brick is held."""
    return TwoTickAction(world.holding, world.put_down)
