"""The candidate trees for a leaf that stopped a sampled episode (:mod:`evobt.plan.repair`).

What the leaf lacked is the condition itself, or the needs of the action's rule that lacks
fewest where it stopped. Each way of bringing that about is a candidate, the smallest
changes first:

- a rule that makes the failing condition true, ``f( C s( checks A ) )``, as the tidy
  planner expands one;
- another rule that makes true the condition of the achiever branch the leaf is in, as one
  more child of that branch's Fallback (first or last): rules whose needs only the world
  makes true (``pick_mug_from_floor`` needs ``mug_on_floor?``) where those hold;
- the failing action with a run of actions before it that brings all its rule's needs
  about, guarded by a condition it makes true, ``f( G s( A1 .. A ) )``, in its place;
- the shortest runs of actions that bring the missing needs about, which may undo what
  blocks them (a brick on the goal spot, on the brick to pick), guarded by a condition of
  the pool false where they start and true after them, ``f( G s( A1 .. Ak ) )``, or not
  guarded. Each goes right before the leaf and, as the paper resolves conflicts, further
  left: before each earlier sibling in a Sequence and each enclosing node. A run put
  further left is found from what held there (as that node was first and last ticked in
  the episode), and keeps what the actions after it need, as planned, unless their guard
  holds.

An action that failed with every need of its rule holding failed by a fault, or because
the world's state made its way impossible: a parcel on the floor, which the plan's ``pick``
(needing the robot at the table only) cannot take. The rules tell the two apart: where
another rule for what it was after needs something only the world makes true, and that
holds, the world has made the other way the one that can work, and it is tried
(:meth:`Candidates.world_alternatives`); a fault leaves no such mark.

Candidates use the pool's leaves only and are normalised; repair leaves out any that still
breaks a structural rule.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any, Protocol

from evobt.genome.tokens import FALLBACK, SEQUENCE
from evobt.plan.prepare import apply, shortest_runs
from evobt.plan.shape import (
    Control,
    Node,
    Path,
    Step,
    clone,
    insert_before,
    leaves,
    mark,
    node_at,
    normalize,
    path_to,
    replace,
    sequence,
)
from evobt.plan.trace import Trace
from evobt.tasks.planning import ActionRule, PlanningModel

GUARDS = 2
"""Guards tried for one run of actions."""
RUNS = 4
"""Shortest runs of actions tried for one place, each ending in a different state."""


class Expander(Protocol):
    """What repair needs of the tidy planner: its setting and how it expands a condition."""

    task: Any
    model: PlanningModel
    pool: str
    goal: tuple[str, ...]
    checked: set[str]
    actions: set[str]
    conditions: set[str]

    def attempt(self, rule: ActionRule, state: frozenset[str]) -> Control: ...

    def usable_achievers(self, name: str) -> list[ActionRule]: ...


class Candidates:
    """The candidates of one planner; what they put in is marked ``mark`` (see
    :func:`~evobt.plan.shape.without`), so that a later repair can take it out again."""

    def __init__(self, planner: Expander) -> None:
        self.planner, self.model = planner, planner.model
        self.rules = [rule for rule in planner.model.rules if rule.action in planner.actions]
        self.mark = 1

    # ----- what is missing -----

    def missing(self, culprit: Step, state: frozenset[str]) -> frozenset[str]:
        """What the stopping leaf lacked: a condition itself; for an action, the needs that
        do not hold of its rule that lacks fewest (none: it failed by a fault)."""
        if culprit.token in self.planner.conditions:
            return frozenset((culprit.token,))
        rule = self.lacking_rule(culprit, state)
        return frozenset(rule.needs) - state if rule is not None else frozenset()

    def lacking_rule(self, action: Step, state: frozenset[str]) -> ActionRule | None:
        """The rule of ``action`` whose needs lack fewest in ``state`` (its own first)."""
        rules = [rule for rule in self.model.rules if rule.action == action.token]
        if action.rule is not None:
            rules = [action.rule, *(rule for rule in rules if rule is not action.rule)]
        return min(rules, key=lambda rule: len(set(rule.needs) - state), default=None)

    def for_leaf(self, root: Node, culprit: Step, missing: frozenset[str], trace: Trace) -> Iterator[Node]:
        """Every candidate tree for a leaf that lacked ``missing``, the smallest changes first."""
        path = path_to(root, culprit)
        assert path is not None, "the culprit is a leaf of the tree"
        if culprit.token in self.planner.conditions:
            for rule in self.planner.usable_achievers(culprit.token):
                expansion = Control(FALLBACK, [Step(culprit.token, wanted_by=culprit.wanted_by),
                                               self.planner.attempt(rule, trace.state)])
                yield normalize(_replaced(root, path, expansion), self.planner.conditions)
        yield from self.alternatives(root, path, trace.state)
        if culprit.token not in self.planner.conditions:
            yield from self.guarded_attempts(root, path, trace)
        for position in _positions(root, path):
            yield from self.runs_before(root, position, path, missing, trace)

    def world_alternatives(self, root: Node, culprit: Step, state: frozenset[str]) -> Iterator[Node]:
        """For an action that failed with every need of its rule holding: the rules that
        :meth:`alternatives` would add and that need something only the world makes true,
        holding in ``state``. That the world brought about what such a rule needs marks a
        state where the plan's way may be impossible rather than unlucky (a parcel on the
        floor, where only picking it from there can work); a fault leaves no such mark."""
        path = path_to(root, culprit)
        assert path is not None, "the culprit is a leaf of the tree"
        return self.alternatives(root, path, state, world_made_needed=True)

    def alternatives(self, root: Node, path: Path, state: frozenset[str],
                     world_made_needed: bool = False) -> Iterator[Node]:
        """Another rule for the condition of the nearest achiever branch around the leaf at
        ``path``, as one more child of its Fallback, first or last, where what only the world
        makes true of its needs holds (``world_made_needed``: rules that need some of it only)."""
        for depth in range(len(path) - 1, -1, -1):
            fallback = node_at(root, path[:depth])
            if not (isinstance(fallback, Control) and fallback.kind == FALLBACK):
                continue
            head = fallback.children[0]
            if not (isinstance(head, Step) and head.token in self.planner.conditions):
                continue
            present = {leaf.token for leaf in leaves(fallback)}
            world_made = set(self.model.world_made())
            for rule in self.planner.usable_achievers(head.token):
                made_by_world = set(rule.needs) & world_made
                if rule.action in present or not made_by_world <= state or (world_made_needed and not made_by_world):
                    continue
                for at in (1, len(fallback.children)):
                    tree = clone(root)
                    node = node_at(tree, path[:depth])
                    assert isinstance(node, Control)
                    node.children.insert(at, mark(self.planner.attempt(rule, state), self.mark))
                    yield normalize(tree, self.planner.conditions)
            return

    def guarded_attempts(self, root: Node, path: Path, trace: Trace) -> Iterator[Node]:
        """The failing action A, with a run of actions before it that brings about all its
        rule's needs, guarded by a condition of the pool it makes true: ``f( G s( A1 .. A ) )``
        in its place. After A, what the later nodes need still holds."""
        action = node_at(root, path)
        assert isinstance(action, Step)
        rule = self.lacking_rule(action, trace.state)
        if rule is None or id(action) not in trace.seen:
            return
        kept_steps = [(guard, step) for guard, step in self.moved_past(root, path, path) if step is not action]
        needs = frozenset(rule.needs)
        for start in dict.fromkeys(trace.seen[id(action)]):
            kept = [(guard, self.rule_needs(step, start) & start) for guard, step in kept_steps]

            def reached(holding: frozenset[str], kept: list = kept) -> bool:
                if not needs <= holding:
                    return False
                done = apply(holding, rule)
                return all(guard in done or kept_needs <= done for guard, kept_needs in kept)

            for run in shortest_runs(start, reached, self.rules, RUNS):
                after = start
                for step_rule in [*run, rule]:
                    after = apply(after, step_rule)
                steps: list[Node] = [Step(r.action, rule=r, prepared=True) for r in run]
                attempt = sequence([*steps, Step(action.token, rule=rule, prepared=True)])
                for guard in self.guards([*run, rule], start, after):
                    yield normalize(_replaced(root, path, Control(FALLBACK, [Step(guard), attempt])),
                                    self.planner.conditions)

    def runs_before(self, root: Node, position: Path, culprit_path: Path, missing: frozenset[str],
                    trace: Trace) -> Iterator[Node]:
        """Guarded runs of actions that bring ``missing`` about, put before the node at
        ``position``, found from what held as that node was first and last ticked."""
        first_leaf = next(leaves(node_at(root, position)))
        if id(first_leaf) not in trace.seen:
            return
        starts = dict.fromkeys(trace.seen[id(first_leaf)])
        moved_past = self.moved_past(root, position, culprit_path)
        for start in starts:
            kept = [(guard, self.rule_needs(step, start) & start) for guard, step in moved_past]

            def reached(holding: frozenset[str], kept: list = kept) -> bool:
                return missing <= holding and all(guard in holding or needs <= holding for guard, needs in kept)

            for run in shortest_runs(start, reached, self.rules, RUNS):
                if not run:
                    continue
                after = start
                for rule in run:
                    after = apply(after, rule)
                actions: list[Node] = [Step(rule.action, rule=rule, prepared=True) for rule in run]
                for guard in self.guards(run, start, after):
                    yield self.inserted(root, position, Control(FALLBACK, [Step(guard), sequence(actions)]))
                yield self.inserted(root, position, sequence(list(actions)))

    def moved_past(self, root: Node, position: Path, culprit_path: Path) -> list[tuple[str | None, Step]]:
        """The actions that run after a subtree put before the node at ``position``: from that
        node to the end of the Sequence it is in (or of the node itself, when it is in none),
        each with the guard of its nearest achiever branch that does not hold the culprit."""
        parent = node_at(root, position[:-1]) if position else None
        in_sequence = isinstance(parent, Control) and parent.kind == SEQUENCE
        span = parent.children[position[-1]:] if in_sequence else [node_at(root, position)]
        passed = []
        for step in (leaf for node in span for leaf in leaves(node)):
            if step.token in self.planner.conditions:
                continue
            step_path = path_to(root, step)
            assert step_path is not None
            guard = None
            for depth in range(len(step_path) - 1, -1, -1):
                if culprit_path[:depth] == step_path[:depth]:
                    break
                node = node_at(root, step_path[:depth])
                head = node.children[0] if isinstance(node, Control) and node.kind == FALLBACK else None
                if isinstance(head, Step) and head.token in self.planner.conditions:
                    guard = head.token
                    break
            passed.append((guard, step))
        return passed

    def rule_needs(self, step: Step, state: frozenset[str]) -> frozenset[str]:
        """The needs of the rule ``step`` is there for, as planned; else of the rule its
        action acts by in ``state`` (none, if none applies)."""
        if step.rule is not None:
            return frozenset(step.rule.needs)
        for rule in self.model.rules:
            if rule.action == step.token and set(rule.needs) <= state:
                return frozenset(rule.needs)
        return frozenset()

    def guards(self, run: list[ActionRule], start: frozenset[str], after: frozenset[str]) -> list[str]:
        """Conditions of the pool false at ``start`` and true after ``run``: those its last
        rule makes true first."""
        made = [name for rule in reversed(run) for name in rule.makes_true]
        found = [name for name in dict.fromkeys([*made, *sorted(after)])
                 if name in self.planner.checked and name not in start and name in after]
        return found[:GUARDS]

    def inserted(self, root: Node, position: Path, new: Node) -> Node:
        """``root`` with ``new`` run right before the node at ``position``, marked."""
        return normalize(insert_before(clone(root), position, mark(new, self.mark)), self.planner.conditions)


def _replaced(root: Node, path: Path, new: Node) -> Node:
    tree = clone(root)
    return replace(tree, node_at(tree, path), new)


def _positions(root: Node, path: Path) -> list[Path]:
    """Where a new subtree may go, nearest first: before the leaf at ``path``, before each
    earlier sibling in a Sequence, then the same around each enclosing node."""
    found: dict[Path, None] = {}
    for depth in range(len(path), -1, -1):
        here = path[:depth]
        found.setdefault(here)
        parent = node_at(root, here[:-1]) if here else None
        if isinstance(parent, Control) and parent.kind == SEQUENCE:
            for index in range(here[-1] - 1, -1, -1):
                found.setdefault((*here[:-1], index))
    return list(found)


