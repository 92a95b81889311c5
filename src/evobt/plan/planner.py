"""Backward chaining from a goal, checked in the task's simulator (``evobt plan``).

In the manner of Colledanchise, Almeida and Ögren (ICRA 2019): start from a Sequence of
the goal conditions and play it in the simulator. While the episode fails:

- a condition that fails becomes ``f( C s( N1 .. Nk A ) )``: C, or an action A whose
  rule makes C true, preceded by the rule's needs that the pool can check. With
  ``alternatives``, when several uncertain rules make C true and the pool can check what
  marks each as tried, C becomes ``f( C s( f( T1 s( .. A1 ) ) f( T2 s( .. A2 ) ) .. ) )``:
  each untried one in turn, so a failed attempt moves on to the next on the next tick
  (scenario 2: search table 0, then 1, then 2);
- an action that fails gets, right before it, the shortest run of actions that brings
  about its needs the tree cannot check (:mod:`evobt.plan.prepare`), once.

It stops when the goal holds at the end of the episode, or when nothing more can be
expanded. With ``repair``, at a level where actions fail or the start varies, the plan is
then repaired on sampled episodes of that level (:mod:`evobt.plan.repair`). The tree it
gives obeys the GP's structural rules and uses only the run's pool, so learning can start
from it as it is.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.genome.forms import tree_to_text
from evobt.genome.rules import rule_violations
from evobt.genome.tokens import FALLBACK, Tree
from evobt.plan.prepare import shortest_preparation, usable_rules
from evobt.plan.repair import Repair, repair_plan
from evobt.plan.shape import (
    Control,
    Node,
    Step,
    last_child_conditions,
    normalize,
    parent_of,
    replace,
    sequence,
    to_tokens,
)
from evobt.plan.trace import Trace, simulate
from evobt.tasks.base import noise_free
from evobt.tasks.planning import ActionRule, PlanningModel

MAX_EXPANSIONS = 60


class PlanError(EvobtError):
    """A goal the planner cannot work towards, said in one line."""


@dataclass(frozen=True)
class Plan:
    """The planned tree; ``reached``: the goal holds at the end of the simulated
    episode at ``level``; ``stopped``: why planning ended short of it; ``repair``: what
    repairing it on the run's level did (None: not repaired)."""

    tree: Tree
    goal: tuple[str, ...]
    level: str
    pool: str
    expansions: int
    reached: bool
    stopped: str = ""
    repair: Repair | None = None

    @property
    def text(self) -> str:
        return tree_to_text(self.tree)


def planning_level(task: Any, faults: str) -> str:
    """The level the planner simulates: ``faults`` when nothing fails there, else the
    task's first level where nothing fails (plans are made for the nominal case)."""
    if noise_free(task, faults):
        return faults
    return next((level for level in task.fault_levels if noise_free(task, level)), faults)


def _model_of(task: Any) -> PlanningModel:
    model = getattr(task, "planning_model", None)
    name = getattr(task, "name", "the task")
    if model is None:
        raise PlanError(f"task {name!r} declares no preconditions and effects (a planning_model)")
    if not (callable(getattr(task, "reset", None)) and callable(getattr(task, "make_behavior", None))):
        raise PlanError(f"task {name!r} cannot be planned for: it needs reset() and make_behavior() to simulate a tree")
    return model


class _Planner:
    def __init__(self, task: Any, model: PlanningModel, pool: str, level: str, goal: tuple[str, ...],
                 alternatives: bool) -> None:
        self.task, self.model, self.pool, self.level, self.goal = task, model, pool, level, goal
        self.try_alternatives = alternatives
        vocabulary = task.pools[pool].vocabulary
        self.checked = set(vocabulary.conditions)
        self.actions = set(vocabulary.actions)
        self.conditions = set(task.vocabulary.conditions)

    # ----- the two expansions -----

    def preparing(self, rule: ActionRule) -> list[ActionRule]:
        """The rules that may bring about ``rule``'s unchecked needs (:mod:`evobt.plan.prepare`)."""
        return usable_rules(self.model.rules, self.actions, set(rule.needs) & self.checked)

    def usable_achievers(self, name: str) -> list[ActionRule]:
        """The rules that make ``name`` true, of actions in the pool and not needing ``name``."""
        return [rule for rule in self.model.achievers(name) if rule.action in self.actions and name not in rule.needs]

    def alternatives(self, name: str) -> list[ActionRule]:
        """The uncertain rules to try in turn for ``name``, in declaration order: when
        asked for, and when at least two make it true with a mark the pool can check."""
        if not self.try_alternatives:
            return []
        tried = [rule for rule in self.usable_achievers(name)
                 if rule.tried in self.checked and rule.tried != name]
        return tried if len(tried) > 1 else []

    def achiever(self, name: str, wanted_by: ActionRule | None) -> ActionRule:
        """The rule to make condition ``name`` true: of an action in the pool, not needing
        the condition itself; first one that needs nothing only the world makes true, then
        the one that also brings about most of what the rule wanting the condition needs
        and cannot check."""
        usable = self.usable_achievers(name)
        if not usable:
            raise PlanError(f"no action in pool {self.pool!r} makes {name!r} true, so the goal cannot be reached")
        wanted = set(wanted_by.needs) - self.checked if wanted_by else set()
        world_made = set(self.model.world_made())
        return max(usable, key=lambda rule: (not set(rule.needs) & world_made, len(wanted & set(rule.makes_true)),
                                             -usable.index(rule)))

    def expected(self, state: frozenset[str], rule: ActionRule) -> frozenset[str]:
        """What should hold when ``rule``'s action is reached: ``state``, after the checked
        needs that do not hold yet were brought about by their own achievers (what only the
        world makes true, it has: the action is reached only then)."""
        holding = frozenset(state)
        world_made = set(self.model.world_made())
        for name in rule.needs:
            if name in world_made:
                holding |= {name}
            elif name in self.checked and name not in holding:
                achiever = self.achiever(name, rule)
                path = shortest_preparation(holding, achiever.needs, self.preparing(achiever))
                if path is None:
                    holding |= set(achiever.needs)
                for step in [*(path or []), achiever]:
                    holding = (holding - set(step.makes_false)) | set(step.makes_true)
        return holding

    def expand_condition(self, step: Step, state: frozenset[str]) -> Control:
        """``f( C s( checks A ) )``, or C's alternatives each guarded by its mark."""
        condition = Step(step.token, wanted_by=step.wanted_by)
        alternatives = self.alternatives(step.token)
        if not alternatives:
            return Control(FALLBACK, [condition, self.attempt(self.achiever(step.token, step.wanted_by), state)])
        untried = [Control(FALLBACK, [Step(rule.tried), self.attempt(rule, state)]) for rule in alternatives]
        return Control(FALLBACK, [condition, sequence(untried)])

    def attempt(self, rule: ActionRule, state: frozenset[str]) -> Control:
        """``s( checks A )``: A comes with the actions that bring about its unchecked needs
        when they can be foreseen from ``state``, the world where the condition failed."""
        checks: list[Node] = [Step(name, wanted_by=rule) for name in rule.needs if name in self.checked]
        action = Step(rule.action, rule=rule)
        preparation = shortest_preparation(self.expected(state, rule), rule.needs, self.preparing(rule)) or []
        action.prepared = bool(preparation)
        steps: list[Node] = [Step(r.action, rule=r, prepared=True) for r in preparation]
        return sequence([*checks, *steps, action])

    def prepare(self, root: Node, step: Step, trace: Trace) -> str:
        """Put the actions that bring about ``step``'s unchecked needs before it; '' when
        done, else why it cannot be."""
        rule = step.rule
        if rule is None or step.prepared:
            return f"{step.token!r} still fails in the simulated episode"
        step.prepared = True
        preparing = self.preparing(rule)
        preparation = shortest_preparation(trace.state, rule.needs, preparing)
        if preparation is None:
            missing = [name for name in rule.needs if name not in trace.state]
            unmade = [name for name in missing if not any(name in r.makes_true for r in preparing)]
            if unmade:
                raise PlanError(f"no action in pool {self.pool!r} makes {unmade[0]!r} true "
                                f"(needed by {step.token!r}), so the goal cannot be reached")
            return f"no run of actions brings about what {step.token!r} needs ({', '.join(missing)})"
        if not preparation:
            return f"{step.token!r} fails although what it needs holds"
        parent = parent_of(root, step)
        steps: list[Node] = [Step(r.action, rule=r, prepared=True) for r in preparation]
        if parent is None or parent.kind == FALLBACK:
            replace(root, step, sequence([*steps, step]))
        else:
            at = parent.children.index(step)
            parent.children[at:at] = steps
        return ""

    # ----- the loop -----

    def run(self) -> tuple[Node, int, str]:
        """The tidy plan's tree, its expansions, and why it stopped short of the goal ('' if not)."""
        root: Node = sequence([Step(name) for name in self.goal])
        stopped = ""
        expansions = 0
        while True:
            root = normalize(root, self.conditions)
            trace = simulate(self.task, self.level, self.model, root, self.goal)
            if trace.goal_holds:
                break
            culprit = trace.culprit(root)
            if culprit is None:
                running = trace.root_status == Status.RUNNING
                stopped = "the simulated episode ran out of ticks" if running else "the goal does not hold"
                break
            if expansions >= MAX_EXPANSIONS:
                stopped = f"{MAX_EXPANSIONS} expansions did not reach the goal"
                break
            if culprit.token in self.model.world_made():
                stopped = f"only the world makes {culprit.token!r} true"
                break
            expansions += 1
            if culprit.token in self.conditions:
                root = replace(root, culprit, self.expand_condition(culprit, trace.state))
            else:
                stopped = self.prepare(root, culprit, trace)
                if stopped:
                    break
        return self.within_rules(root, trace.state), expansions, stopped

    def reaches(self, root: Node) -> bool:
        return simulate(self.task, self.level, self.model, root, self.goal).goal_holds

    def within_rules(self, root: Node, state: frozenset[str]) -> Node:
        """A condition left as a last child (a goal that held from the start) is expanded
        as if it had failed in ``state``; then the tree must break no structural rule."""
        for _ in range(MAX_EXPANSIONS):
            root = normalize(root, self.conditions)
            trailing = next(last_child_conditions(root, self.conditions), None)
            if trailing is None:
                break
            root = replace(root, trailing, self.expand_condition(trailing, state))
        tree = to_tokens(root)
        problems = rule_violations(tree, self.task.vocabulary, set(self.task.pools[self.pool].leaves))
        if problems:
            raise PlanError(f"the planned tree breaks a structural rule: {problems[0]}")
        return root


def make_plan(task: Any, *, faults: str | None = None, pool: str | None = None,
              goal: Sequence[str] | None = None, alternatives: bool = True, repair: bool = False,
              seed: int = 0) -> Plan:
    """Plan a tree for ``task`` at fault level ``faults`` (its pool by default) towards
    ``goal`` (the task's declared goal by default). ``alternatives``: try the uncertain
    rules that make a condition true in turn; without, the first one only (the plans of
    the ``plan-racing`` presets, which learn from them). ``repair``: where ``faults`` is
    not noise-free, repair the plan on sampled episodes of it, drawn from ``seed``
    (:mod:`evobt.plan.repair`)."""
    model = _model_of(task)
    faults = faults if faults is not None else task.default_faults
    if faults not in task.fault_levels:
        raise PlanError(f"unknown fault level {faults!r}; the task has {', '.join(task.fault_levels)}")
    if pool is None:
        pool = task.pool_for(faults) if hasattr(task, "pool_for") else task.default_pool
    if pool not in task.pools:
        raise PlanError(f"unknown pool {pool!r}; the task has {', '.join(task.pools)}")
    goal = tuple(goal) if goal else model.goal
    for name in goal:
        if not task.vocabulary.is_condition(name):
            raise PlanError(f"goal {name!r} is not a condition of task {task.name!r}")
        if name not in task.pools[pool].leaves:
            raise PlanError(f"goal {name!r} is not in pool {pool!r}, so no tree of the run can check it")
    planner = _Planner(task, model, pool, planning_level(task, faults), goal, alternatives)
    root, expansions, stopped = planner.run()
    repaired = None
    if repair and not noise_free(task, faults):
        root, repaired = repair_plan(planner, root, faults, seed)
    reached = planner.reaches(root)
    return Plan(to_tokens(root), goal, planner.level, pool, expansions, reached, "" if reached else stopped,
                repaired)
