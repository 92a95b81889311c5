"""The actions that bring about what a tree cannot check, found from the rules alone.

A need outside the run's pool (or a fact, which no leaf checks) cannot sit in the tree
as a condition. When an action fails for want of such needs, the planner puts, right
before it, the shortest run of actions that makes all of the action's needs true: a
breadth-first search over the declared rules, from what holds in the simulated world at
that moment. It uses no rule that makes true a need the tree checks: such a need is a
condition in the tree, with its own fallback, where the tree can react to it.
"""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence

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
    return shortest_run(state, lambda holding: wanted <= holding, rules)


def shortest_run(state: frozenset[str], reached: Callable[[frozenset[str]], bool],
                 rules: Sequence[ActionRule]) -> list[ActionRule] | None:
    """The fewest rules, in order, after which ``reached`` holds, from ``state``; [] when it
    holds already, None when none of at most :data:`MAX_PREPARATION` do. Ties go to the
    rule declared first."""
    runs = shortest_runs(state, reached, rules, 1)
    return runs[0] if runs else None


def shortest_runs(state: frozenset[str], reached: Callable[[frozenset[str]], bool],
                  rules: Sequence[ActionRule], most: int) -> list[list[ActionRule]]:
    """Up to ``most`` runs of the fewest rules after which ``reached`` holds, each ending
    in a different state, in breadth-first order (rules in declaration order): [[]] when
    it holds already, [] when no run of at most :data:`MAX_PREPARATION` does."""
    if reached(state):
        return [[]]
    seen = {state}
    level: list[tuple[frozenset[str], list[ActionRule]]] = [(state, [])]
    while level and len(level[0][1]) < MAX_PREPARATION:
        found: list[list[ActionRule]] = []
        following = []
        for holding, path in level:
            for rule in rules:
                if not set(rule.needs) <= holding:
                    continue
                after = apply(holding, rule)
                if after in seen:
                    continue
                seen.add(after)
                if reached(after):
                    found.append([*path, rule])
                    if len(found) >= most:
                        return found
                else:
                    following.append((after, [*path, rule]))
        if found:
            return found
        level = following
    return []


def apply(state: frozenset[str], rule: ActionRule) -> frozenset[str]:
    """What holds after ``rule`` in ``state``."""
    return (state - set(rule.makes_false)) | set(rule.makes_true)
