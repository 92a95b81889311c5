"""``check_task``: try a task the way learning will use it, and say what is wrong, in words.

In the spirit of gymnasium's environment checker. It checks, in this order, and stops
early only when later steps could not even start:

1. attributes: ``name``, ``vocabulary``, ``pools``, ``default_pool``, ``fault_levels``,
   ``default_faults`` and ``score_episode`` exist and have the right types;
2. names: conditions end with ``?``, actions do not, no spaces, each name once; every
   pool is non-empty, has an action and names only vocabulary leaves;
3. behaviors (tasks built on :class:`~evobt.tasks.base.SimulatorTask`): ``make_behavior``
   works for every leaf, and in many random trees of every pool no condition returns
   RUNNING and every leaf returns a :class:`~evobt.engine.Status`;
4. episodes: ``score_episode`` does not raise and returns a finite fitness and a bool
   ``completed``; the same tree on the same stream gives the same outcome, also after
   the global ``random`` (and numpy) generators are reseeded.

Between 2 and 3, a task's optional ``planning_model`` (preconditions and effects) is
checked: names it uses, goals no action makes true, actions that need what only they
make (:func:`evobt.tasks.planning.planning_problems`).

Some findings are not mistakes, and :func:`examine_task` gives them apart, as notes: a
condition that rules need and only the world makes true, and a level said to be noisy
where no tree drew from its stream. Random trees of a task whose draws come late (after
several steps done in order) may never reach one, so the trees tried there include the
pool's actions in a Sequence and in a Fallback, which tries each in turn on every tick;
a task whose trees still never draw is correct as far as the checker can tell.

Random trees come from a fixed seed, so a task gets the same verdict every time; the
global random state is restored afterwards.
"""

from __future__ import annotations

import math
import numbers
import random
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.status import Status
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree, Vocabulary
from evobt.rng import RandomStream
from evobt.tasks.base import SimulatorTask, noise_free
from evobt.tasks.planning import planning_notes, planning_problems

TREE_SEED = 0x7A5C
TREES_PER_POOL = 40
MAX_TREE_LENGTH = 24
REPRODUCIBILITY_TREES = 12
STREAMS = 6
_RESERVED = (SEQUENCE, FALLBACK, UP)


class _Report:
    """The problems and notes found so far, each said once."""

    def __init__(self) -> None:
        self.problems: list[str] = []
        self.notes: list[str] = []

    def add(self, problem: str) -> None:
        _add_once(self.problems, problem)

    def note(self, note: str) -> None:
        _add_once(self.notes, note)


def _add_once(lines: list[str], text: str) -> None:
    line = " ".join(text.split())
    if line not in lines:
        lines.append(line)


def _short(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    if len(text) > 120:
        text = text[:117] + "..."
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _tree_text(tree: Tree) -> str:
    text = tree_to_text(tree)
    return text if len(text) <= 80 else text[:77] + "..."


# ----- 1 and 2: attributes and names -----


def _names(value: object) -> tuple[str, ...] | None:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        return None
    names = tuple(value)  # type: ignore[arg-type]
    return names if all(isinstance(name, str) for name in names) else None


def _check_names(conditions: tuple[str, ...], actions: tuple[str, ...], report: _Report) -> None:
    for name in conditions:
        if not name.endswith("?"):
            report.add(f"condition {name!r} must end with '?'")
    for name in actions:
        if name.endswith("?"):
            report.add(f"action {name!r} must not end with '?' (that marks conditions)")
    for name in conditions + actions:
        if not name or any(character.isspace() for character in name):
            report.add(f"leaf name {name!r} must be non-empty and have no spaces")
        elif name in _RESERVED:
            report.add(f"leaf name {name!r} is reserved for control nodes")
    seen: set[str] = set()
    for name in conditions + actions:
        if name in seen:
            report.add(f"leaf name {name!r} is used more than once")
        seen.add(name)


def _vocabulary(task: object, report: _Report) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    vocabulary = getattr(task, "vocabulary", None)
    if vocabulary is None:
        report.add("the task has no 'vocabulary' (a Vocabulary of its conditions and actions)")
        return None
    conditions = _names(getattr(vocabulary, "conditions", None))
    actions = _names(getattr(vocabulary, "actions", None))
    if conditions is None or actions is None:
        report.add("vocabulary needs 'conditions' and 'actions', each a tuple of strings")
        return None
    if not isinstance(vocabulary, Vocabulary):
        report.add(f"vocabulary is a {type(vocabulary).__name__}, not an evobt.genome.Vocabulary")
    if not actions:
        report.add("the vocabulary has no actions")
    _check_names(conditions, actions, report)
    return conditions, actions


def _check_pools(task: object, leaves: set[str], report: _Report) -> dict[str, tuple[str, ...]]:
    """The leaves of every usable pool, by name."""
    pools = getattr(task, "pools", None)
    if not isinstance(pools, Mapping):
        report.add("the task needs 'pools': a mapping from pool name to Pool")
        return {}
    if not pools:
        report.add("the task has no pools")
    usable: dict[str, tuple[str, ...]] = {}
    for name, pool in pools.items():
        if not isinstance(name, str):
            report.add(f"pool name {name!r} is not a string")
            continue
        vocabulary = getattr(pool, "vocabulary", None)
        conditions = _names(getattr(vocabulary, "conditions", None))
        actions = _names(getattr(vocabulary, "actions", None))
        if conditions is None or actions is None:
            report.add(f"pool {name!r} is a {type(pool).__name__}, not a Pool with a vocabulary")
            continue
        unknown = [token for token in conditions + actions if token not in leaves]
        if unknown:
            report.add(f"pool {name!r} names tokens the vocabulary does not know: {', '.join(map(repr, unknown))}")
        if not conditions and not actions:
            report.add(f"pool {name!r} is empty")
        elif not actions:
            report.add(f"pool {name!r} has no actions (a tree needs at least one)")
        elif not unknown:
            usable[name] = conditions + actions
    default_pool = getattr(task, "default_pool", None)
    if not isinstance(default_pool, str):
        report.add("the task needs 'default_pool': the name of one of its pools")
    elif default_pool not in pools:
        report.add(f"default_pool {default_pool!r} is not one of the pools ({', '.join(map(str, pools))})")
    return usable


def _check_faults(task: object, report: _Report) -> list[str]:
    levels = getattr(task, "fault_levels", None)
    if not isinstance(levels, Mapping):
        report.add("the task needs 'fault_levels': a mapping from level name to its setting")
        return []
    if not levels:
        report.add("the task has no fault levels (give at least one, e.g. 'deterministic')")
    names = [name for name in levels if isinstance(name, str)]
    for name in levels:
        if not isinstance(name, str):
            report.add(f"fault level name {name!r} is not a string")
    default = getattr(task, "default_faults", None)
    if not isinstance(default, str):
        report.add("the task needs 'default_faults': the name of one of its fault levels")
    elif default not in levels:
        report.add(f"default_faults {default!r} is not one of the fault levels ({', '.join(names)})")
    return names


# ----- 3: behaviors -----


def random_trees(leaves: tuple[str, ...], count: int, seed: int = TREE_SEED) -> list[Tree]:
    """Each leaf alone, then ``count`` random well-formed trees over ``leaves``."""
    stream = RandomStream.for_episode(seed, len(leaves))
    trees: list[Tree] = [(leaf,) for leaf in leaves]
    for _ in range(count):
        trees.append(_grow(stream, leaves, 2 + stream.below(MAX_TREE_LENGTH - 1)))
    return trees


def _grow(stream: RandomStream, leaves: tuple[str, ...], length: int) -> Tree:
    root = stream.choice((SEQUENCE, FALLBACK))
    tokens = [root]
    depth = 1
    for _ in range(length - 1):
        if stream.random() < 0.2:
            tokens.append(stream.choice((SEQUENCE, FALLBACK)))
            depth += 1
        tokens.append(stream.choice(leaves))
        if depth > 1 and stream.random() < 0.3:
            tokens.append(UP)
            depth -= 1
    tokens.extend(UP for _ in range(depth))
    return tuple(tokens)


class _Watched:
    """A behavior that reports what it returns: RUNNING from a condition, or no Status."""

    __slots__ = ("behavior", "report", "token")

    def __init__(self, token: str, behavior: Any, report: _Report) -> None:
        self.token = token
        self.behavior = behavior
        self.report = report

    def initialise(self) -> None:
        self.behavior.initialise()

    def update(self) -> Status:
        status = self.behavior.update()
        kind = "condition" if self.token.endswith("?") else "action"
        if not isinstance(status, Status):
            self.report.add(f"{kind} {self.token!r} returned {status!r}, not a Status")
            return Status.FAILURE
        if status == Status.INVALID:
            self.report.add(f"{kind} {self.token!r} returned INVALID (return SUCCESS, FAILURE or RUNNING)")
            return Status.FAILURE
        if status == Status.RUNNING and kind == "condition":
            self.report.add(f"condition {self.token!r} returned RUNNING (conditions must answer at once)")
        return status


def _check_behaviors(task: SimulatorTask, pools: dict[str, tuple[str, ...]], leaves: tuple[str, ...],
                     report: _Report) -> bool:
    """Run random trees with watched leaves; False if the simulator cannot even start."""
    level = task.fault_levels[task.default_faults]
    try:
        world = task.reset(level, RandomStream.for_episode(TREE_SEED, 0))
    except Exception as exc:
        report.add(f"reset raised {_short(exc)}")
        return False
    broken: set[str] = set()
    for token in leaves:
        try:
            behavior = task.make_behavior(token, world)
        except Exception as exc:
            report.add(f"make_behavior({token!r}) raised {_short(exc)}")
            broken.add(token)
            continue
        if not (callable(getattr(behavior, "initialise", None)) and callable(getattr(behavior, "update", None))):
            report.add(f"make_behavior({token!r}) gave a {type(behavior).__name__} without initialise() and update()")
            broken.add(token)
    limits = getattr(task, "limits", EpisodeLimits())
    for name, pool_leaves in pools.items():
        usable = tuple(token for token in pool_leaves if token not in broken)
        if not any(not token.endswith("?") for token in usable):
            continue
        for index, tree in enumerate(random_trees(usable, TREES_PER_POOL)):
            stream = RandomStream.for_episode(TREE_SEED, index)
            try:
                world = task.reset(level, stream)
                root = build_tree(tree, lambda token, world=world: _Watched(token, task.make_behavior(token, world),
                                                                            report))
                run_episode(root, limits)
            except Exception as exc:
                report.add(f"an episode of {_tree_text(tree)!r} (pool {name!r}) raised {_short(exc)}")
                return True
    return True


# ----- 4: episodes -----


def _outcome_problem(outcome: object) -> str | None:
    fitness = getattr(outcome, "fitness", None)
    completed = getattr(outcome, "completed", None)
    if fitness is None or completed is None:
        return f"returned a {type(outcome).__name__}, not an EpisodeOutcome with fitness and completed"
    if isinstance(fitness, bool) or not isinstance(fitness, numbers.Real):
        return f"gave fitness {fitness!r}, which is not a number"
    if not math.isfinite(fitness):
        return f"gave fitness {fitness!r}, which is not a finite number"
    if not _is_bool(completed):
        return f"gave completed {completed!r}, which is not a bool"
    return None


def _is_bool(value: object) -> bool:
    return isinstance(value, bool) or type(value).__name__ in ("bool_", "bool") and hasattr(value, "item")


def _key(outcome: Any) -> tuple[float, bool]:
    return float(outcome.fitness), bool(outcome.completed)


@contextmanager
def _global_generators_kept() -> Iterator[Callable[[int], None]]:
    """Yields a function that reseeds the global generators; their states are restored after."""
    state = random.getstate()
    try:
        import numpy
    except ImportError:  # pragma: no cover - numpy is a dependency
        numpy = None
    numpy_state = numpy.random.get_state() if numpy is not None else None

    def reseed(seed: int) -> None:
        random.seed(seed)
        if numpy is not None:
            numpy.random.seed(seed)

    try:
        yield reseed
    finally:
        random.setstate(state)
        if numpy is not None:
            numpy.random.set_state(numpy_state)


def _is_noise_free(task: Any, level: str) -> bool:
    try:
        return noise_free(task, level)
    except Exception:
        return level == "deterministic"


def _check_episodes(task: Any, trees: list[Tree], levels: list[str], report: _Report) -> None:
    score = task.score_episode
    with _global_generators_kept() as reseed:
        for level in levels:
            varied = drawn = False
            for tree in trees:
                try:
                    reseed(1)
                    first = score(tree, level, RandomStream.for_episode(TREE_SEED, 1))
                    problem = _outcome_problem(first)
                    if problem:
                        report.add(f"score_episode {problem} (tree {_tree_text(tree)!r}, level {level!r})")
                        return
                    reseed(1)
                    again = score(tree, level, RandomStream.for_episode(TREE_SEED, 1))
                    if _outcome_problem(again) or _key(again) != _key(first):
                        report.add(
                            f"level {level!r} is not reproducible: the same tree and stream gave "
                            f"{_key(first)} then {_key(again)} (tree {_tree_text(tree)!r}); keep no state "
                            "between episodes and draw only from the stream"
                        )
                        return
                    reseed(2)
                    reseeded = score(tree, level, RandomStream.for_episode(TREE_SEED, 1))
                    if _outcome_problem(reseeded) or _key(reseeded) != _key(first):
                        report.add(
                            f"level {level!r} depends on the global random generator: reseeding it changed "
                            f"{_key(first)} to {_key(reseeded)} (tree {_tree_text(tree)!r}); draw only from the stream"
                        )
                        return
                    if not varied:
                        for k in range(2, 2 + STREAMS):
                            stream = RandomStream.for_episode(TREE_SEED, k)
                            start = stream.state
                            other = score(tree, level, stream)
                            drawn = drawn or stream.state != start
                            if _key(other) != _key(first):
                                varied = True
                                break
                except Exception as exc:
                    report.add(f"score_episode raised {_short(exc)} (tree {_tree_text(tree)!r}, level {level!r})")
                    return
            if not varied and not _is_noise_free(task, level):
                how = "drew from their streams but" if drawn else "never drew from the stream they were given and"
                report.note(
                    f"level {level!r} is said to be noisy, yet {len(trees)} trees {how} gave the same outcome on "
                    f"{STREAMS + 1} streams: right if its simulator draws only where these trees never get, "
                    "wrong if it draws from anything but the stream it is given"
                )


def _episode_trees(pools: dict[str, tuple[str, ...]], default_pool: object, vocabulary: Any) -> list[Tree]:
    leaves = pools.get(default_pool) if isinstance(default_pool, str) else None
    if leaves is None:
        leaves = next(iter(pools.values()))
    return random_trees(leaves, REPRODUCIBILITY_TREES) + deep_trees(leaves, vocabulary)


def deep_trees(leaves: tuple[str, ...], vocabulary: Any) -> list[Tree]:
    """Trees that get further than random ones: the actions of ``leaves`` in a Sequence, and
    in a Fallback, which tries each in turn on every tick until one runs or succeeds, in
    both orders."""
    actions = [leaf for leaf in leaves if vocabulary.is_action(leaf)]
    if len(actions) < 2:
        return []
    return [(SEQUENCE, *actions, UP), (FALLBACK, *actions, UP), (FALLBACK, *reversed(actions), UP)]


@dataclass(frozen=True)
class TaskCheck:
    """What :func:`examine_task` found: ``problems`` (mistakes, which make a task be
    refused) and ``notes`` (worth knowing, not mistakes), one line each."""

    problems: list[str]
    notes: list[str]


def examine_task(task: object) -> TaskCheck:
    """The mistakes found in ``task`` and the notes on it (see :class:`TaskCheck`)."""
    report = _Report()
    try:
        _check(task, report)
    except Exception as exc:  # a property or method of the task failed where no step expected it
        report.add(f"checking the task raised {_short(exc)}")
    return TaskCheck(report.problems, report.notes)


def check_task(task: object) -> list[str]:
    """Every mistake found in ``task``, each in one line of words; an empty list means none.

    >>> from evobt.tasks.registry import load_task
    >>> check_task(load_task("bricks"))
    []
    """
    return examine_task(task).problems


def _check(task: object, report: _Report) -> None:
    for attribute in ("name", "default_pool", "default_faults"):
        if not isinstance(getattr(task, attribute, None), str):
            report.add(f"the task needs {attribute!r}, a string")
    name = getattr(task, "name", None)
    if isinstance(name, str) and (not name or any(character.isspace() for character in name)):
        report.add(f"task name {name!r} must be non-empty and have no spaces")
    if not callable(getattr(task, "score_episode", None)):
        report.add("the task needs a method score_episode(tree, faults, stream) -> EpisodeOutcome")
    vocabulary = _vocabulary(task, report)
    leaves = vocabulary[0] + vocabulary[1] if vocabulary else ()
    pools = _check_pools(task, set(leaves), report)
    levels = _check_faults(task, report)
    if report.problems or not pools or not levels:
        return
    model = getattr(task, "planning_model", None)
    if model is not None:
        for problem in planning_problems(model, task.vocabulary):  # type: ignore[attr-defined]
            report.add(problem)
        if not report.problems:
            for note in planning_notes(model, task.vocabulary):  # type: ignore[attr-defined]
                report.note(note)
    if isinstance(task, SimulatorTask) and not _check_behaviors(task, pools, leaves, report):
        return
    trees = _episode_trees(pools, getattr(task, "default_pool", None), task.vocabulary)  # type: ignore[attr-defined]
    _check_episodes(task, trees, levels, report)
