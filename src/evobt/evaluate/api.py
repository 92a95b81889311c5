"""``evobt.evaluate``: a tree's fitness over episodes, as a user asks for it."""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from evobt.errors import EvobtError
from evobt.evaluate.evaluators import Evaluator, get_evaluator
from evobt.evaluate.scoring import make_task_scorer
from evobt.genome.forms import read_tree, tree_to_text
from evobt.genome.rules import check_well_formed
from evobt.genome.tokens import Tree, Vocabulary, tree_length
from evobt.rng import MAX_SEED
from evobt.tasks.base import Task
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.faults import FaultLevel
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.task import PickPlaceTask
from evobt.tasks.registry import load_task, scenario_options

MAX_EPISODES = 10_000_000


@dataclass(frozen=True)
class Evaluation:
    """Per-episode results of one tree and their summary."""

    tree: Tree
    fitness: list[float] = field(repr=False)
    completed: list[bool] = field(repr=False)

    @property
    def episodes(self) -> int:
        return len(self.fitness)

    @property
    def length(self) -> int:
        return tree_length(self.tree)

    @property
    def fitness_mean(self) -> float:
        return math.fsum(self.fitness) / len(self.fitness)

    @property
    def fitness_std(self) -> float:
        """Population standard deviation over the episodes."""
        if len(self.fitness) < 2:
            return 0.0
        mean = self.fitness_mean
        return math.sqrt(math.fsum((value - mean) ** 2 for value in self.fitness) / len(self.fitness))

    @property
    def completed_fraction(self) -> float:
        return sum(self.completed) / len(self.completed)

    def summary(self) -> dict[str, object]:
        return {
            "tree": tree_to_text(self.tree),
            "fitness_mean": self.fitness_mean,
            "fitness_std": self.fitness_std,
            "completed_fraction": self.completed_fraction,
            "episodes": self.episodes,
            "length": self.length,
        }


def _as_tree(tree: str | Sequence[str], vocabulary: Vocabulary = VOCABULARY) -> Tree:
    if isinstance(tree, str):
        return read_tree(tree, vocabulary)
    tokens = tuple(tree)
    check_well_formed(tokens, vocabulary)
    return tokens


def check_run_numbers(episodes: int, seed: int) -> None:
    if isinstance(episodes, bool) or not isinstance(episodes, int) or not 1 <= episodes <= MAX_EPISODES:
        raise EvobtError(f"episodes must be a whole number from 1 to {MAX_EPISODES}, not {episodes!r}")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= MAX_SEED:
        raise EvobtError(f"seed must be a whole number from 0 to 2**63-1, not {seed!r}")


def _evaluate_task(
    task: Task, trees: Iterable[str | Sequence[str]], faults: object, episodes: int, seed: int
) -> list[Evaluation]:
    """Any task other than pick-and-place: scored as learning scores it, episode by episode."""
    level = task.default_faults if faults is None else faults
    if not isinstance(level, str) or level not in task.fault_levels:
        known = ", ".join(task.fault_levels)
        raise EvobtError(f"unknown fault level {level!r} of task {task.name}; known levels: {known}")
    check_run_numbers(episodes, seed)
    score = make_task_scorer(task, level, seed)
    results = []
    for tree in trees:
        tokens = _as_tree(tree, task.vocabulary)
        fitness, completed = score([tokens] * episodes, range(episodes))
        results.append(Evaluation(tokens, [float(value) for value in fitness], [bool(done) for done in completed]))
    return results


def evaluate_many(
    trees: Iterable[str | Sequence[str]],
    *,
    task: str | Task = "pickplace",
    scenario: int = 1,
    faults: str | FaultLevel | None = None,
    delta: float = 0.0,
    episodes: int = 20,
    seed: int = 0,
    engine: str | Evaluator = "auto",
) -> list[Evaluation]:
    """Score each tree on episodes ``0 .. episodes-1`` of ``seed``.

    ``task`` is a name (``pickplace``, ``bricks``, ``package.module:NAME``) or a task
    object. ``faults`` defaults to ``deterministic`` on pick-and-place and to the task's
    ``default_faults`` otherwise; ``scenario`` and ``delta`` go to the tasks that take them
    (``pickplace``, ``mujoco``), ``engine`` is an option of pick-and-place only.
    """
    if isinstance(task, PickPlaceTask):
        scenario, delta, task = task.scenario, task.delta, "pickplace"
    if task != "pickplace":
        if isinstance(task, str):
            task_object = load_task(task, **scenario_options(scenario, delta))
        elif scenario != 1 or delta != 0:
            raise EvobtError("scenario and delta go to a task made by name (pickplace, mujoco), not to an object")
        else:
            task_object = task
        if engine not in ("auto", "reference"):
            raise EvobtError(f"engine {engine!r} scores the pickplace task only; other tasks score their own episodes")
        return _evaluate_task(task_object, trees, faults, episodes, seed)
    if faults is None:
        faults = "deterministic"
    settings = PickPlaceSettings.of(scenario, faults, delta)
    check_run_numbers(episodes, seed)
    evaluator = get_evaluator(engine) if isinstance(engine, str) else engine
    indices = range(episodes)
    results = []
    for tree in trees:
        tokens = _as_tree(tree)
        fitness, completed = evaluator.score(tokens, settings, seed, indices)
        results.append(Evaluation(tokens, list(fitness), list(completed)))
    return results


def evaluate(
    tree: str | Sequence[str],
    *,
    task: str | Task = "pickplace",
    scenario: int = 1,
    faults: str | FaultLevel | None = None,
    delta: float = 0.0,
    episodes: int = 20,
    seed: int = 0,
    engine: str | Evaluator = "auto",
) -> Evaluation:
    """Score one tree (text form, JSON form or token list) on a task (pick-and-place by default).

    >>> evaluate("f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) "
    ...          "down pick move_place place ) )").completed_fraction
    1.0
    """
    (result,) = evaluate_many(
        [tree], task=task, scenario=scenario, faults=faults, delta=delta, episodes=episodes, seed=seed, engine=engine
    )
    return result
