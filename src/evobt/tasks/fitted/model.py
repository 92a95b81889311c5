"""The fitted model: counts made from detailed episodes, and its file (``model.json``).

For each abstract state and action the model keeps the outcomes the action had there,
each a result (success, failure, or running on: a change made half way), the change it made to the state, the ticks it
acted, its mean task time, and how many times it was seen. For each state seen it keeps
the mean cost read in the detailed world and how often the task was complete there; for
each world of an episode, the states it started in. For each action, the change its
start tick makes (a flag it raises while it runs), and its *restart rule*: the
(feature, value) pairs of which any one, holding, keeps its result (the pose of a move,
the held block of a pick; the head up, or an arm action running, for ``up``), chosen to
agree with the restarts the episodes showed.
"""

from __future__ import annotations

import itertools
import json
import math
from collections import Counter, defaultdict
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evobt.engine.episode import EpisodeLimits
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.genome.tokens import Vocabulary
from evobt.tasks.fitted.record import Change, EpisodeLog, State, change_between

FORMAT = "evobt-model/1"
MAX_RULE_FEATURES = 3
"""A restart rule reads at most this many features (every rule of the paper's task reads one or two)."""


@dataclass(frozen=True)
class Outcome:
    result: Status
    """SUCCESS or FAILURE: the action ends; RUNNING: it changes the state and goes on."""
    change: tuple[tuple[int, int], ...]
    """(feature, new value) for each feature the action changed."""
    ticks: int
    time: float
    count: int


@dataclass(frozen=True)
class StateFacts:
    count: int
    cost: float
    completed: float
    """The share of its observations in which the task was complete."""


@dataclass(frozen=True)
class TaskShape:
    """What the detailed task tells the fit besides its episodes."""

    features: tuple[str, ...]
    vocabulary: Vocabulary
    pools: dict[str, tuple[str, tuple[str, ...]]]
    """Pool name -> (description, leaves)."""
    default_pool: str
    limits: EpisodeLimits
    length_weight: float
    time_weight: float


@dataclass
class FittedModel:
    """Everything ``--task model:PATH`` plays, and where it came from."""

    source: dict[str, Any]
    """The detailed task, its options and fault level, and the episodes fitted."""
    shape: TaskShape
    starts: list[dict[State, tuple[int, float]]]
    """Per world of an episode: start state -> (count, mean start time)."""
    states: dict[State, StateFacts]
    transitions: dict[tuple[State, str], tuple[Outcome, ...]]
    launches: dict[str, Change]
    """Action -> what its start tick sets (:func:`launch_changes`)."""
    restart_rules: dict[str, Change | None]
    """Action -> the (feature, value) pairs of which one, holding, keeps its result; None:
    it always runs again."""
    _nearest: dict[State, StateFacts] = field(default_factory=dict, repr=False, compare=False)
    _unseen: dict[str, tuple[tuple[Outcome, ...], tuple[Outcome, ...]]] = field(
        default_factory=dict, repr=False, compare=False)
    _goals: dict[str, Change] | None = field(default=None, repr=False, compare=False)

    # the detailed task's shape, read through: a model plays what its task declared
    features = property(lambda self: self.shape.features)
    vocabulary = property(lambda self: self.shape.vocabulary)
    pools = property(lambda self: self.shape.pools)
    default_pool = property(lambda self: self.shape.default_pool)
    limits = property(lambda self: self.shape.limits)
    length_weight = property(lambda self: self.shape.length_weight)
    time_weight = property(lambda self: self.shape.time_weight)

    @property
    def condition_features(self) -> dict[str, int]:
        return {token: self.features.index(token) for token in self.vocabulary.conditions}

    def outcomes(self, state: State, action: str) -> tuple[tuple[Outcome, ...], bool]:
        """The outcomes of ``action`` in ``state``, and whether they are a fallback's.

        An unseen pair where the action's goal already holds (a pair of its restart rule
        other than a flag: a move to where the robot stands, a ``localise`` when localised)
        succeeds at once, changing nothing. Any other unseen pair **stalls**: the action
        runs on, changing nothing, each tick taking its mean time per acting tick over the
        states it was seen in (none seen: the mean over every action). What the data do
        not show, the model does not promise: neither progress nor an early end. A search
        exploits every optimistic guess: a nearest seen state's outcomes let a move
        succeed unlocalised, and the learner built on that; a failure ends an episode
        after five, so a tree that wandered on after finishing the task looked as quick as
        one that stopped. ``--via-model`` plays the learner's trees in the detailed task
        to widen what the data show."""
        seen = self.transitions.get((state, action))
        if seen is not None:
            return seen, False
        if action not in self._unseen:
            per_tick = self._time_per_tick(action)
            self._unseen[action] = ((Outcome(Status.SUCCESS, (), 1, per_tick, 1),),
                                    (Outcome(Status.RUNNING, (), 1, per_tick, 1),))
        done, stall = self._unseen[action]
        goal = self.goals.get(action, ())
        return (done if any(state[i] == v for i, v in goal) else stall), True

    @property
    def goals(self) -> dict[str, Change]:
        """Action -> the pairs of its restart rule that are not flags (what it achieves)."""
        if self._goals is None:
            flags = {pair for change in self.launches.values() for pair in change}
            self._goals = {a: tuple(p for p in rule if p not in flags)
                           for a, rule in self.restart_rules.items() if rule is not None}
        return self._goals

    def _time_per_tick(self, action: str) -> float:
        mine = [o for (_, a), outs in self.transitions.items() if a == action for o in outs]
        outcomes = mine or [o for outs in self.transitions.values() for o in outs]
        ticks = sum(o.ticks * o.count for o in outcomes)
        return sum(o.time * o.count for o in outcomes) / ticks if ticks else 0.0

    def facts(self, state: State) -> tuple[StateFacts, bool]:
        """The cost and completion of ``state``; an unseen one (seen transitions lead to
        seen states, so only a world stopped while an action ran leaves one) takes those of
        the nearest seen state: fewest features differing, then the most seen."""
        facts = self.states.get(state)
        if facts is not None:
            return facts, False
        if state not in self._nearest:
            best = min(self.states.items(), key=lambda item: (_distance(item[0], state), -item[1].count, item[0]))
            self._nearest[state] = best[1]
        return self._nearest[state], True

    def noise_free(self) -> bool:
        """Whether every seen state and action has one outcome and every world one start."""
        return all(len(o) == 1 for o in self.transitions.values()) and all(len(s) == 1 for s in self.starts)


def _distance(a: State, b: State) -> int:
    return sum(x != y for x, y in zip(a, b, strict=True))


# ----- fitting -----


def fit_model(shape: TaskShape, logs: Sequence[EpisodeLog], source: dict[str, Any]) -> FittedModel:
    """Count the episodes' steps, states and restarts into a model."""
    if not logs:
        raise EvobtError("a model needs at least one detailed episode")
    worlds = len(logs[0].parts)
    starts: list[dict[State, list[float]]] = [defaultdict(lambda: [0, 0.0]) for _ in range(worlds)]
    states: dict[State, list[float]] = defaultdict(lambda: [0, 0.0, 0.0])
    grouped: dict[tuple[State, str], dict[tuple[Status, Change, int], list[float]]] = defaultdict(
        lambda: defaultdict(lambda: [0, 0.0])
    )
    restarts: Counter[tuple[State, str, bool]] = Counter()
    launches: Counter[tuple[str, Change]] = Counter()
    successes: dict[str, list[tuple[State, State]]] = defaultdict(list)
    for log in logs:
        for index, part in enumerate(log.parts):
            start = starts[index][part.start.state]
            start[0] += 1
            start[1] += part.start.time
            assert part.end is not None
            for o in (part.start, *part.seen, part.end):
                facts = states[o.state]
                facts[0] += 1
                facts[1] += o.cost
                facts[2] += o.completed
            run_starts: dict[str, State] = {}
            for step in part.steps:
                change = change_between(step.before, step.after)
                counts = grouped[(step.before, step.action)][(step.result, change, step.ticks)]
                counts[0] += 1
                counts[1] += step.time
                started = run_starts.pop(step.action, step.before)
                if step.result == Status.RUNNING:
                    run_starts[step.action] = started
                elif step.result == Status.SUCCESS:
                    successes[step.action].append((started, step.after))
            restarts.update(part.restarts)
            launches.update(part.launches)
    transitions = {
        key: tuple(
            Outcome(result, change, ticks, total / count, int(count))
            for (result, change, ticks), (count, total) in sorted(outcomes.items())
        )
        for key, outcomes in grouped.items()
    }
    conditions = set(shape.vocabulary.conditions)
    launch = launch_changes(launches)
    flags = sorted({pair for change in launch.values() for pair in change})
    rules = {
        action: restart_rule(successes.get(action, []), _restarts_of(restarts, action), shape.features,
                             conditions, flags)
        for action in shape.vocabulary.actions
    }
    return FittedModel(
        source={**source, "episodes": len(logs), "steps": sum(len(p.steps) for log in logs for p in log.parts)},
        shape=shape,
        starts=[{s: (int(c), t / c) for s, (c, t) in sorted(w.items())} for w in starts],
        states={s: StateFacts(int(c), cost / c, done / c) for s, (c, cost, done) in sorted(states.items())},
        transitions=transitions,
        launches={a: c for a, c in launch.items() if c},
        restart_rules=rules,
    )


def launch_changes(launches: Counter[tuple[str, Change]]) -> dict[str, Change]:
    """What each action's start tick sets: every feature some launch of it changed, to the
    value it was most often changed to (a flag already raised by another action shows no
    change, so a launch that changed nothing says nothing)."""
    values: dict[str, Counter[tuple[int, int]]] = defaultdict(Counter)
    for (action, change), count in launches.items():
        for pair in change:
            values[action][pair] += count
    result = {}
    for action, counts in sorted(values.items()):
        best: dict[int, tuple[int, int]] = {}
        for (feature, value), count in sorted(counts.items()):
            if feature not in best or count > best[feature][1]:
                best[feature] = (value, count)
        result[action] = tuple((feature, value) for feature, (value, _) in sorted(best.items()))
    return result


def _restarts_of(restarts: Counter[tuple[State, str, bool]], action: str) -> list[tuple[State, bool, int]]:
    return [(state, emptied, count) for (state, a, emptied), count in sorted(restarts.items()) if a == action]


def restart_rule(
    successes: Sequence[tuple[State, State]],
    restarts: Sequence[tuple[State, bool, int]],
    features: Sequence[str],
    conditions: Iterable[str],
    flags: Sequence[tuple[int, int]] = (),
) -> Change | None:
    """The (feature, value) pairs of which any one, holding, keeps an action's result.

    Candidates are the values every success left and at least one success changed, and
    the flags actions raise as they start. Of their sets (up to :data:`MAX_RULE_FEATURES`)
    that hold a value of the first kind, the one that agrees with most restarts seen
    (memory emptied exactly when no pair holds); then the smallest, then the one reading
    most of the task's conditions. An action never seen to succeed always runs again, as
    a failed action does."""
    if not successes:
        return None
    after_values = [set(after[i] for _, after in successes) for i in range(len(features))]
    candidates = [
        (i, next(iter(values)))
        for i, values in enumerate(after_values)
        if len(values) == 1 and any(before[i] != after[i] for before, after in successes)
    ]
    if not candidates:
        return None
    named = set(conditions)
    goals = set(candidates)
    candidates += [flag for flag in flags if flag not in goals]

    def agreement(rule: Change) -> int:
        return sum(count for state, emptied, count in restarts if emptied != any(state[i] == v for i, v in rule))

    rules = [r for size in range(1, min(MAX_RULE_FEATURES, len(candidates)) + 1)
             for r in itertools.combinations(candidates, size) if goals.intersection(r)]
    return min(rules, key=lambda r: (-agreement(r), len(r), -sum(features[i] in named for i, _ in r), r))


# ----- the file -----


def model_to_data(model: FittedModel) -> dict[str, Any]:
    return {
        "format": FORMAT,
        "source": model.source,
        "features": list(model.features),
        "conditions": list(model.vocabulary.conditions),
        "actions": list(model.vocabulary.actions),
        "pools": {name: {"description": d, "leaves": list(leaves)} for name, (d, leaves) in model.pools.items()},
        "default_pool": model.default_pool,
        "limits": {"max_ticks": model.limits.max_ticks, "max_failures": model.limits.max_failures,
                   "successes_in_a_row": model.limits.successes_in_a_row},
        "weights": {"length": model.length_weight, "time": model.time_weight},
        "starts": [[{"state": list(s), "count": c, "time": t} for s, (c, t) in w.items()] for w in model.starts],
        "states": [{"state": list(s), "count": f.count, "cost": f.cost, "completed": f.completed}
                   for s, f in model.states.items()],
        "transitions": [
            {"state": list(s), "action": a,
             "outcomes": [{"result": o.result.name.lower(), "change": [list(c) for c in o.change], "ticks": o.ticks,
                           "time": o.time, "count": o.count} for o in outcomes]}
            for (s, a), outcomes in model.transitions.items()
        ],
        "launches": {a: [list(p) for p in c] for a, c in model.launches.items()},
        "restart_rules": {a: None if r is None else [list(p) for p in r] for a, r in model.restart_rules.items()},
    }


def save_model(model: FittedModel, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    temporary = path.with_name(path.name + ".part")
    temporary.write_text(json.dumps(model_to_data(model), indent=1) + "\n")
    temporary.replace(path)


def load_model(path: str | Path) -> FittedModel:
    """The model in ``path``; a file that is not one is a one-line error naming the problem."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise EvobtError(f"cannot read model {str(path)!r}: {exc.strerror or exc}") from None
    try:
        data = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise EvobtError(f"model {str(path)!r} is not JSON: {exc}") from None
    try:
        return model_from_data(data)
    except EvobtError as exc:
        raise EvobtError(f"model {str(path)!r}: {exc}") from None
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as exc:
        what = f"missing {exc}" if isinstance(exc, KeyError) else f"{type(exc).__name__}: {exc}"
        raise EvobtError(f"model {str(path)!r} is malformed ({what})") from None


def model_from_data(data: Any) -> FittedModel:
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise EvobtError(f"not an evobt model (its 'format' should be {FORMAT!r})")
    features = tuple(_strings(data["features"], "features"))
    vocabulary = Vocabulary(tuple(_strings(data["conditions"], "conditions")),
                            tuple(_strings(data["actions"], "actions")))
    missing = [c for c in vocabulary.conditions if c not in features]
    if missing:
        raise EvobtError(f"conditions without a feature: {', '.join(missing)}")
    width = len(features)
    pools = {str(name): (str(p["description"]), tuple(_strings(p["leaves"], f"pool {name}")))
             for name, p in data["pools"].items()}
    for name, (_, leaves) in pools.items():
        unknown = [leaf for leaf in leaves if not vocabulary.knows(leaf)]
        if unknown:
            raise EvobtError(f"pool {name!r} names leaves outside the vocabulary: {', '.join(unknown)}")
    default_pool = str(data["default_pool"])
    if default_pool not in pools:
        raise EvobtError(f"default_pool {default_pool!r} is not one of its pools")
    limits = EpisodeLimits(**{k: _positive_int(v, k) for k, v in data["limits"].items()})
    weights = data["weights"]
    starts = [{_state(s["state"], width): (_positive_int(s["count"], "count"), _number(s["time"], "time"))
               for s in world} for world in data["starts"]]
    if not starts or any(not world for world in starts):
        raise EvobtError("every world needs a start state")
    states = {_state(s["state"], width): StateFacts(_positive_int(s["count"], "count"), _number(s["cost"], "cost"),
                                                    _share(s["completed"])) for s in data["states"]}
    if not states:
        raise EvobtError("no states")
    transitions: dict[tuple[State, str], tuple[Outcome, ...]] = {}
    for t in data["transitions"]:
        action = str(t["action"])
        if action not in vocabulary.actions:
            raise EvobtError(f"a transition of unknown action {action!r}")
        outcomes = tuple(Outcome(_result(o["result"]), tuple(_change(c, width) for c in o["change"]),
                                 _positive_int(o["ticks"], "ticks"), _number(o["time"], "time"),
                                 _positive_int(o["count"], "count")) for o in t["outcomes"])
        if not outcomes:
            raise EvobtError(f"a transition of {action!r} without outcomes")
        transitions[(_state(t["state"], width), action)] = outcomes
    rules = {str(a): None if r is None else tuple(_change(p, width) for p in r)
             for a, r in data["restart_rules"].items()}
    launches = {str(a): tuple(_change(p, width) for p in c) for a, c in data["launches"].items()}
    shape = TaskShape(features, vocabulary, pools, default_pool, limits,
                      _number(weights["length"], "weights.length"), _number(weights["time"], "weights.time"))
    return FittedModel(dict(data.get("source", {})), shape, starts, states, transitions, launches, rules)


RESULTS = {"success": Status.SUCCESS, "failure": Status.FAILURE, "running": Status.RUNNING}


def _result(name: Any) -> Status:
    if name not in RESULTS:
        raise EvobtError(f"an outcome's result should be one of {', '.join(RESULTS)}, not {name!r}")
    return RESULTS[name]


def _strings(values: Any, what: str) -> list[str]:
    if not isinstance(values, list) or not all(isinstance(v, str) for v in values):
        raise EvobtError(f"'{what}' should be a list of names")
    return values


def _state(values: Any, width: int) -> State:
    if not isinstance(values, list) or len(values) != width or not all(isinstance(v, int) for v in values):
        raise EvobtError(f"a state should be {width} integers, not {values!r}")
    return tuple(values)


def _change(pair: Any, width: int) -> tuple[int, int]:
    feature, value = pair
    if not isinstance(feature, int) or not 0 <= feature < width or not isinstance(value, int):
        raise EvobtError(f"a change should be [feature, value] with a feature below {width}, not {pair!r}")
    return feature, value


def _positive_int(value: Any, what: str) -> int:
    if not isinstance(value, int) or isinstance(value, bool) or value < 1:
        raise EvobtError(f"'{what}' should be a positive integer, not {value!r}")
    return value


def _number(value: Any, what: str) -> float:
    if not isinstance(value, int | float) or isinstance(value, bool) or not math.isfinite(value):
        raise EvobtError(f"'{what}' should be a finite number, not {value!r}")
    return float(value)


def _share(value: Any) -> float:
    share = _number(value, "completed")
    if not 0.0 <= share <= 1.0:
        raise EvobtError(f"'completed' should be a share from 0 to 1, not {value!r}")
    return share
