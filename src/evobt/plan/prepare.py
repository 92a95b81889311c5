"""The actions that bring about what a tree cannot check, found from the rules alone.

A need outside the run's pool (or a fact, which no leaf checks) cannot sit in the tree
as a condition. When an action fails for want of such needs, the planner puts, right
before it, the shortest run of actions that makes all of the action's needs true: a
breadth-first search over the declared rules, from what holds in the simulated world at
that moment. It uses no rule that makes true a need the tree checks: such a need is a
condition in the tree, with its own fallback, where the tree can react to it.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Collection, Sequence

from evobt.tasks.planning import ActionRule

MAX_PREPARATION = 8
"""The longest run of actions searched for."""


def usable_rules(rules: Sequence[ActionRule], actions: Collection[str],
                 checked_needs: Collection[str]) -> list[ActionRule]:
    """The rules a preparation may use: of actions in the pool, making none of the checked needs true."""
    return [rule for rule in rules if rule.action in actions and not set(rule.makes_true) & set(checked_needs)]


def shortest_preparation(state: frozenset[str], needs: Collection[str],
                         rules: Sequence[ActionRule]) -> list[ActionRule] | None:
    """The fewest rules, in order, that make every one of ``needs`` hold, starting from
    ``state``; [] when they hold already, None when none of at most
    :data:`MAX_PREPARATION` do. Ties go to the rule declared first."""
    wanted = set(needs)
    if wanted <= state:
        return []
    seen = {state}
    frontier: deque[tuple[frozenset[str], list[ActionRule]]] = deque([(state, [])])
    while frontier:
        holding, path = frontier.popleft()
        if len(path) >= MAX_PREPARATION:
            continue
        for rule in rules:
            if not set(rule.needs) <= holding:
                continue
            after = (holding - set(rule.makes_false)) | set(rule.makes_true)
            if after in seen:
                continue
            if wanted <= after:
                return [*path, rule]
            seen.add(after)
            frontier.append((after, [*path, rule]))
    return None
