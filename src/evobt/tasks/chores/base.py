"""What the chores share: leaves made from tables of conditions, glances and actions.

A chore's *glance* (a look, a scan, a check) is done within its tick and sets what the
robot last saw; its other actions look before they act (:class:`CheckedAction`): done
already, SUCCESS at once; impossible, FAILURE at once; else one tick RUNNING, then the
result, which a fault may make a failure.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from functools import partial
from typing import Any

from evobt.engine.leaves import CheckedAction, Condition, InstantAction
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, tree_length
from evobt.tasks.base import EpisodeOutcome, SimulatorTask

Check = Callable[[Any], bool]
DONE_REWARD, ITEM_REWARD = 100.0, 5.0
"""Every chore pays at the end: ``100 * (task done) + 5 * (items finished) - time - length``."""


class ChoreTask(SimulatorTask):
    """A :class:`SimulatorTask` whose leaves come from three tables, keyed by token:
    ``conditions`` (a check of the world), ``glances`` (an instant action) and
    ``actions`` (``(done, possible, perform)``). Its worlds tell ``done()``, their
    ``finished_items`` and their ``time``, from which every chore's fitness is made."""

    conditions: Mapping[str, Check]
    glances: Mapping[str, Check]
    actions: Mapping[str, tuple[Check, Check, Check]]

    def noise_free(self, faults: str) -> bool:
        return self.fault_levels[faults].noise_free

    def make_behavior(self, token: str, world: Any) -> Behavior:
        # partial, not lambda: a leaf's call is then one Python frame (the table's check), not two
        if token in self.conditions:
            return Condition(partial(self.conditions[token], world))
        if token in self.glances:
            return InstantAction(partial(self.glances[token], world))
        done, possible, perform = self.actions[token]
        return CheckedAction(partial(done, world), partial(possible, world), partial(perform, world))

    def outcome(self, world: Any, tree: Tree, ticks: int) -> EpisodeOutcome:
        done = world.done()
        fitness = DONE_REWARD * done + ITEM_REWARD * world.finished_items - world.time - tree_length(tree)
        return EpisodeOutcome(fitness, done, world.time, ticks)
