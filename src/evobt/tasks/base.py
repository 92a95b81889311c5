"""The Task protocol: what evobt needs to learn trees for a robot of your own.

A task gives

- a **vocabulary**: its conditions (names ending in ``?``, never RUNNING) and actions;
- **pools**: named subsets of the vocabulary a learning run may use;
- **fault levels**: named settings of how often its actions fail (at least one);
- **score_episode**: one episode of a tree at a fault level, drawing every random number
  from the stream it is given, so that the same stream gives the same outcome.

Optional attributes: ``noise_free(level) -> bool`` says which levels never fail (by
default only a level named ``deterministic``; learning re-scores trees at the others),
``pool_for(level) -> str`` picks a pool per level, ``fitness_threshold`` is the
fitness a run must reach to count as learnt in experiment reports, and ``planning_task``
is a task of the same vocabulary whose episodes the planner plays instead, where the
task's own are expensive (MuJoCo plans on the state machine).

Most tasks are a simulator plus leaves plus a fitness: subclass :class:`SimulatorTask`
and write ``reset``, ``make_behavior`` and ``outcome``; it runs the tree with evobt's
tick engine (reactive Sequence and Fallback, :class:`~evobt.engine.EpisodeLimits`), on
its fast path: the tree's shape is worked out once per tree and each episode is ticked by
a compiled loop that calls your behaviors (:mod:`evobt.engine.flat`), with the outcomes
of the readable node engine (:meth:`SimulatorTask.score_episode_on_nodes`).
Keep no state from one episode to the next and draw random numbers only from the
stream: then episode ``k`` is the same for every tree, in every process.
:func:`evobt.check_task` tries a task and reports every mistake it finds in words;
``docs/tasks.md`` builds a task from scratch.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.flat import flat_tree
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree, Vocabulary
from evobt.rng import RandomStream
from evobt.tasks.pickplace.faults import FaultLevel


@dataclass(frozen=True)
class Pool:
    """The leaves a learning run may use, with a line that says what it is for."""

    name: str
    description: str
    vocabulary: Vocabulary

    @property
    def leaves(self) -> tuple[str, ...]:
        return self.vocabulary.leaves


@dataclass(frozen=True)
class EpisodeOutcome:
    """What one episode of a tree gave: its fitness (higher is better) and whether the
    task was completed; ``time`` (task time, in the task's unit) and ``ticks`` are extra."""

    fitness: float
    completed: bool
    time: float = 0.0
    ticks: int = 0


@runtime_checkable
class Task(Protocol):
    name: str
    vocabulary: Vocabulary
    pools: Mapping[str, Pool]
    default_pool: str
    fault_levels: Mapping[str, Any]
    default_faults: str

    def score_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        """One episode of ``tree`` at fault level ``faults``, drawing only from ``stream``."""
        ...


def noise_free(task: Task, faults: str) -> bool:
    """Whether actions never fail at this level: the task says so (``noise_free``), or
    for the paper's task all probabilities are 0; otherwise the level is 'deterministic'."""
    if hasattr(task, "noise_free"):
        return bool(task.noise_free(faults))
    level = task.fault_levels[faults]
    if isinstance(level, FaultLevel):
        return not any((level.locfail, level.pickfail, level.placefail, level.drop, level.lost))
    return faults == "deterministic"


class SimulatorTask:
    """A task made of a simulator, one behavior per leaf, and a fitness.

    Subclasses set ``name``, ``vocabulary``, ``pools``, ``default_pool``,
    ``fault_levels`` and ``default_faults``, and implement the three methods below.
    """

    name: str
    vocabulary: Vocabulary
    pools: Mapping[str, Pool]
    default_pool: str
    fault_levels: Mapping[str, Any]
    default_faults: str
    limits: EpisodeLimits = EpisodeLimits()

    def reset(self, faults: Any, stream: RandomStream) -> Any:
        """A fresh world for one episode (``faults`` is the value of the fault level)."""
        raise NotImplementedError

    def make_behavior(self, token: str, world: Any) -> Behavior:
        """A new behavior for one leaf of the tree, acting on ``world``."""
        raise NotImplementedError

    def outcome(self, world: Any, tree: Tree, ticks: int) -> EpisodeOutcome:
        """Fitness and completion read from the world at the end of the episode."""
        raise NotImplementedError

    def score_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        """One episode on the engine's fast path (:meth:`score_episode_on_flat`)."""
        return self.score_episode_on_flat(tree, faults, stream)

    def score_episode_on_flat(self, tree: Tree, faults: str, stream: RandomStream,
                              compiled: bool | None = None) -> EpisodeOutcome:
        """The episode on the tree's flat form, made once per tree (:mod:`evobt.engine.flat`;
        ``compiled`` as in :meth:`~evobt.engine.flat.FlatTree.play`).

        The same calls of the three methods and of the behaviors, in the same order, as
        :meth:`score_episode_on_nodes`, which builds the tree's node objects anew; a tree
        that is not well formed goes there, to fail as it does."""
        world = self.reset(self.fault_levels[faults], stream)
        flat = flat_tree(tree)
        if flat is None:
            return self._play_on_nodes(world, tree)
        make_behavior = self.make_behavior
        ticks = flat.play([make_behavior(token, world) for token in flat.leaves], self.limits, compiled)
        return self.outcome(world, tree, ticks)

    def score_episode_on_nodes(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        """The same episode on the readable engine (:func:`~evobt.engine.build.build_tree`,
        :func:`~evobt.engine.episode.run_episode`): the definition the fast path is checked against."""
        return self._play_on_nodes(self.reset(self.fault_levels[faults], stream), tree)

    def _play_on_nodes(self, world: Any, tree: Tree) -> EpisodeOutcome:
        root = build_tree(tree, lambda token: self.make_behavior(token, world))
        ticks = run_episode(root, self.limits)
        return self.outcome(world, tree, ticks)


def pool_from_lists(name: str, description: str, conditions: list[str] | tuple[str, ...],
                    actions: list[str] | tuple[str, ...]) -> Pool:
    return Pool(name, description, Vocabulary(tuple(conditions), tuple(actions)))
