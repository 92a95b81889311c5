"""Confirmation in a detailed simulator: a learned tree counts when it also holds there.

The state machine is fast because it leaves things out; a detailed simulator (MuJoCo,
``confirm_in = "mujoco"``) shows what it left out, such as a second ``localise`` whose
turn of the base sweeps the cubes off the goal while the arm is stretched over it. So
the run's final candidates, best in the state machine first (the reported tree, then the
final selection's runners-up, which include each island's best), are played there too,
``confirm_in_candidates`` of them that behave differently (of candidates whose screening
episodes in the state machine come out exactly alike, only the first is played):

- each on :data:`MACHINE_EPISODES` state-machine episodes and on up to
  ``confirm_in_episodes`` episodes of the detailed simulator at each level checked:
  without faults, and at the run's level when it has faults and the detailed task
  models it;
- a candidate *holds* when at every level its success rate there is no lower than in
  the state machine by more than ``confirm_in_slack``;
- the detailed episodes are played :data:`CHUNK` at a time, level after level in turn,
  and a candidate is given up as soon as its failures at one level are more than holding
  allows: a tree that fails every episode costs a few episodes, not all of them. The
  chunk does not depend on the number of workers, so neither does the result;
- the reported tree is the first candidate that holds clearly, losing no more than half
  the slack (:data:`~evobt.learn.detailed_play.CLEAR_SHARE`): one that holds only at the
  line, such as 0.88 against a state-machine 0.97, holds on fresh episodes about half the
  time, so the others are tried before it is settled for.

When none of the ``confirm_in_candidates`` holds clearly, :mod:`evobt.learn.repair`
searches the trees a few edits from the best one, within ``confirm_in_repair_episodes``
detailed episodes, for one that does. If none does, of the trees played that hold, the one
whose worst level lost least is reported (the earliest of equals); if nothing holds, the
best candidate is reported and the record says it does not hold.

Every candidate meets the same episodes in each simulator (common random numbers), drawn
from seeds of their own, so the confirmation repeats exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from evobt.genome.tokens import Tree
from evobt.gp.config import LearnConfig
from evobt.gp.structure import StructureChecker
from evobt.learn.detailed_play import Checked, Confirmer
from evobt.learn.repair import distinct, repair
from evobt.tasks.base import Task


@dataclass
class Confirmation:
    task: str
    levels: tuple[str, ...]
    chosen: Checked
    holds: bool
    tried: list[Checked]
    repaired: bool
    detailed_episodes: int
    machine_episodes: int

    def as_dict(self, slack: float) -> dict[str, Any]:
        return {
            "task": self.task,
            "levels": list(self.levels),
            "slack": slack,
            "holds": self.holds,
            "repaired": self.repaired,
            "chosen": self.chosen.as_dict(slack),
            "tried": [checked.as_dict(slack) for checked in self.tried],
            "detailed_episodes": self.detailed_episodes,
            "state_machine_episodes": self.machine_episodes,
        }



def confirm_in_detail(
    config: LearnConfig,
    machine: Task,
    candidates: list[Tree],
    checker: StructureChecker,
    engine: str = "auto",
    tell: Callable[[str], None] = lambda text: None,
    tidied: Callable[[Tree], Tree] = lambda tree: tree,
) -> Confirmation:
    """The first of ``candidates`` (best first) that holds clearly in ``config.confirm_in``, else a
    repaired one that does, else the tree played that holds losing least. Each candidate is
    played as ``tidied`` gives it (the run's tidying, for a runner-up that never had it), so a
    reported candidate is tidy too."""
    confirmer = Confirmer(config, machine, engine, tell)
    tried: list[Checked] = []
    played_trees: set[Tree] = set()
    try:
        for number, candidate in enumerate(distinct(confirmer, candidates)[: config.confirm_in_candidates], start=1):
            tree = tidied(candidate)
            if tree in played_trees:
                continue
            played_trees.add(tree)
            checked = confirmer.check(tree, f"candidate {number}")
            tried.append(checked)
            if checked.holds_clearly(confirmer.slack):
                return _result(confirmer, checked, True, tried, repaired=False)
        played = len(tried)
        repaired = repair(confirmer, tried[0], checker, tried)
        if repaired is not None:
            return _result(confirmer, repaired, True, tried, repaired=True)
        held = [checked for checked in tried if checked.holds(confirmer.slack)]
        if not held:
            return _result(confirmer, tried[0], False, tried, repaired=False)
        chosen = max(held, key=Checked.margin)
        a_candidate = any(chosen is candidate for candidate in tried[:played])
        return _result(confirmer, chosen, True, tried, repaired=not a_candidate)
    finally:
        confirmer.close()


def _result(confirmer: Confirmer, chosen: Checked, holds: bool, tried: list[Checked], repaired: bool) -> Confirmation:
    return Confirmation(
        confirmer.config.confirm_in, confirmer.levels, chosen, holds, tried, repaired,
        confirmer.detailed_episodes, confirmer.machine_episodes,
    )
