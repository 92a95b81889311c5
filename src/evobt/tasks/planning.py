"""Preconditions and effects of a task's actions: what the planner (``evobt plan``) reads.

A task may declare a :class:`PlanningModel` as its ``planning_model`` attribute:

- ``goal``: the conditions that say the task is done (the planner's default goal);
- ``rules``: one :class:`ActionRule` per way an action changes the world: the action,
  the conditions it ``needs``, and those it ``makes_true`` and ``makes_false``. An action
  whose effect depends on the state (``place_at_goal`` puts down whichever brick is held)
  gets one rule per case. A rule whose effects the world decides, not its needs, names
  the condition that says it was ``tried`` (scenario 2's pick at table k finds the cube
  only where it lies, and marks ``tablek_visited?`` either way): the planner then tries
  such rules in turn, each once. A rule may need what no rule makes true, only the world
  (``pick_from_floor`` needs ``cup_on_floor?``, and only a slip puts the cup there): the
  planner uses it where the world made its need true;
- ``facts``: names for what the vocabulary has no condition for (where the robot stands,
  say). Rules may need and change facts; a tree can never check one, so the planner
  brings them about with actions run unconditionally, right before the action that
  needs them.

Declarations are data: :func:`planning_model_from_toml` reads the same model from a TOML
text, which keeps them next to the task's pools. :func:`planning_problems` is the part of
:func:`evobt.check_task` that checks them; :func:`planning_notes` says what only the world
makes true.
"""

from __future__ import annotations

import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from evobt.errors import EvobtError
from evobt.genome.tokens import Vocabulary


@dataclass(frozen=True)
class ActionRule:
    """One way ``action`` changes the world: when ``needs`` hold, it makes ``makes_true``
    true and ``makes_false`` false.

    ``tried``, when given, is one of ``makes_true`` that the action makes true even when
    its other effects do not come about: the rule is uncertain (no condition foresees
    whether it works), and the tree can tell that it was tried.
    """

    action: str
    needs: tuple[str, ...] = ()
    makes_true: tuple[str, ...] = ()
    makes_false: tuple[str, ...] = ()
    tried: str = ""

    def __post_init__(self) -> None:
        for name in ("needs", "makes_true", "makes_false"):
            object.__setattr__(self, name, tuple(getattr(self, name)))


@dataclass(frozen=True)
class PlanningModel:
    """A task's goal, the facts the vocabulary cannot check, and its action rules."""

    goal: tuple[str, ...]
    rules: tuple[ActionRule, ...]
    facts: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "goal", tuple(self.goal))
        object.__setattr__(self, "rules", tuple(self.rules))
        object.__setattr__(self, "facts", tuple(self.facts))

    def achievers(self, name: str) -> tuple[ActionRule, ...]:
        """The rules that make ``name`` true, in declaration order."""
        return tuple(rule for rule in self.rules if name in rule.makes_true)

    def names(self) -> set[str]:
        """Every condition or fact a rule or the goal mentions."""
        named = set(self.goal)
        for rule in self.rules:
            named.update(rule.needs, rule.makes_true, rule.makes_false)
        return named

    def world_made(self) -> tuple[str, ...]:
        """What rules need but no rule makes true, in the order first needed: only the world
        brings it about (a cup that slipped to the floor), so a rule needing it applies only
        where the world did."""
        made = {name for rule in self.rules for name in rule.makes_true}
        needed = dict.fromkeys(name for rule in self.rules for name in rule.needs)
        return tuple(name for name in needed if name not in made)


def _strings(entry: Mapping[str, Any], key: str, where: str) -> tuple[str, ...]:
    value = entry.get(key, [])
    if not isinstance(value, list) or not all(isinstance(item, str) for item in value):
        raise EvobtError(f"{where}: {key!r} must be a list of names")
    return tuple(value)


RULE_KEYS = {"action", "needs", "makes_true", "makes_false", "tried"}


def planning_model_from_toml(text: str, source: str = "planning declarations") -> PlanningModel:
    """The model of a TOML text: ``goal`` and ``facts`` lists, and ``[[rule]]`` tables
    with ``action``, ``needs``, ``makes_true``, ``makes_false`` and, for an uncertain
    rule, ``tried``."""
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise EvobtError(f"{source} is not valid TOML: {exc}") from None
    unknown = set(table) - {"goal", "facts", "rule"}
    if unknown:
        raise EvobtError(f"{source}: unknown key {sorted(unknown)[0]!r} (expected goal, facts and [[rule]] tables)")
    entries = table.get("rule", [])
    if not isinstance(entries, list):
        raise EvobtError(f"{source}: 'rule' must be an array of tables ([[rule]])")
    rules = []
    for number, entry in enumerate(entries, start=1):
        where = f"{source}, rule {number}"
        extra = set(entry) - RULE_KEYS
        if extra:
            raise EvobtError(f"{where}: unknown key {sorted(extra)[0]!r}")
        action = entry.get("action")
        if not isinstance(action, str):
            raise EvobtError(f"{where}: 'action' must name an action")
        lists = (_strings(entry, key, where) for key in ("needs", "makes_true", "makes_false"))
        tried = entry.get("tried", "")
        if not isinstance(tried, str):
            raise EvobtError(f"{where}: 'tried' must name a condition")
        rules.append(ActionRule(action, *lists, tried=tried))
    return PlanningModel(_strings(table, "goal", source), tuple(rules), _strings(table, "facts", source))


def _listed(names: Iterable[str]) -> str:
    return ", ".join(repr(name) for name in names)


def planning_notes(model: PlanningModel, vocabulary: Vocabulary) -> list[str]:
    """What is worth knowing about a sound model, one sentence each: the conditions only
    the world makes true."""
    return [f"planning: no action makes {name!r} true, only the world; the planner uses the rules "
            "that need it where it holds" for name in model.world_made() if vocabulary.is_condition(name)]


def planning_problems(model: object, vocabulary: Vocabulary) -> list[str]:
    """What is wrong with a task's planning model, one sentence each. A rule may need a
    condition no rule makes true (see :meth:`PlanningModel.world_made`)."""
    if not isinstance(model, PlanningModel):
        return [f"planning_model is a {type(model).__name__}, not an evobt.tasks.PlanningModel"]
    problems: list[str] = []
    facts = set(model.facts)
    for fact in model.facts:
        if vocabulary.knows(fact):
            problems.append(f"planning fact {fact!r} is also a leaf of the vocabulary (a fact is what no leaf checks)")
    if not model.goal:
        problems.append("the planning goal is empty")
    for name in model.goal:
        if not vocabulary.is_condition(name):
            problems.append(f"planning goal {name!r} is not a condition of the vocabulary")
    for number, rule in enumerate(model.rules, start=1):
        where = f"planning rule {number} ({rule.action})"
        if not vocabulary.is_action(rule.action):
            problems.append(f"{where}: {rule.action!r} is not an action of the vocabulary")
        for key in ("needs", "makes_true", "makes_false"):
            unknown = [name for name in getattr(rule, key) if not vocabulary.is_condition(name) and name not in facts]
            if unknown:
                problems.append(f"{where}: {key} names {_listed(unknown)}, neither a condition nor a declared fact")
        if not rule.makes_true and not rule.makes_false:
            problems.append(f"{where} changes nothing (give makes_true or makes_false)")
        if rule.tried and (rule.tried not in rule.makes_true or not vocabulary.is_condition(rule.tried)):
            problems.append(f"{where}: tried names {rule.tried!r}, which must be a condition it makes true")
    known = set(vocabulary.conditions) | facts
    for name in model.goal:
        if name in known and not model.achievers(name):
            problems.append(f"planning: no action makes goal {name!r} true")
    for name in model.world_made():
        if name in facts:
            problems.append(f"planning: no action makes fact {name!r} true (facts change by the rules alone, "
                            "so the rules that need it never apply)")
    for number, rule in enumerate(model.rules, start=1):
        for name in rule.needs:
            makers = model.achievers(name)
            if makers and all(maker.action == rule.action for maker in makers):
                problems.append(
                    f"planning rule {number} ({rule.action}) needs {name!r}, which only {rule.action!r} makes true"
                )
    return problems
