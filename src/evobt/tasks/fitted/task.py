"""``--task model:PATH``: a fitted model played as a fast task of the Task API.

An episode plays each of the model's worlds in turn (one, or the three layouts of
scenario 2), as the detailed task did. A world starts in a state drawn from those its
detailed episodes started in. Conditions read their feature of the state. An action
keeps the two-tick memory of the paper's leaves: it starts on one tick; on its first
acting tick it draws one of the outcomes seen for the state and itself, acts for that
outcome's ticks (each adding its share of the time), then applies the outcome's change
and remembers the result (a result of RUNNING draws again, from the new state, on the
next acting tick); it runs again when ticked while no pair of its restart rule
holds. Its start tick makes the change the episodes showed (a flag raised). The
fitness is the detailed task's, read from the end state: minus the tree's size and the
time at the task's weights, minus the mean cost seen in that state. Episodes run on the
compiled loop (:mod:`.compiled`) where it is built, with the same outcomes.
Every draw comes from the episode's stream.
"""

from __future__ import annotations

import itertools
from bisect import bisect_right
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path

from evobt.engine.build import build_tree
from evobt.engine.episode import run_episode
from evobt.engine.flat import flat_tree
from evobt.engine.leaves import Condition
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome, Pool, pool_from_lists
from evobt.tasks.fitted.compiled import MACHINE, machine_tables
from evobt.tasks.fitted.model import FittedModel, Outcome, load_model
from evobt.tasks.fitted.record import Change, State, with_change


def _draw(cumulative: tuple[int, ...], stream: RandomStream) -> int:
    """An index drawn in proportion to the counts whose running sums are ``cumulative``."""
    pick = stream.below(cumulative[-1])
    return bisect_right(cumulative, pick)


def _running_sums(counts: list[int]) -> tuple[int, ...]:
    return tuple(itertools.accumulate(counts))


Keeper = Callable[[State], bool]


def _keeper(rule: tuple[tuple[int, int], ...] | None) -> Keeper:
    """Whether an action of this restart rule keeps its result in a state: one of its pairs holds."""
    if rule is None:
        return lambda state: False
    if len(rule) == 1:
        ((i, v),) = rule
        return lambda state: state[i] == v
    return lambda state: any(state[i] == v for i, v in rule)


class _Tables:
    """A model's lookups in the forms an episode reads fastest, made once per task."""

    def __init__(self, model: FittedModel) -> None:
        self.model = model
        self.keepers = {action: _keeper(model.restart_rules.get(action)) for action in model.vocabulary.actions}
        self.starts = [(list(world.items()), _running_sums([c for c, _ in world.values()])) for world in model.starts]
        self._draws: dict[tuple[State, str], tuple[tuple[Outcome, ...], tuple[int, ...], bool]] = {}

    def draws(self, state: State, action: str) -> tuple[tuple[Outcome, ...], tuple[int, ...], bool]:
        key = (state, action)
        found = self._draws.get(key)
        if found is None:
            outcomes, fallback = self.model.outcomes(state, action)
            found = self._draws[key] = (outcomes, _running_sums([o.count for o in outcomes]), fallback)
        return found


class ModelWorld:
    """One world of an episode: its state, the task time, and how much ran on fallbacks."""

    __slots__ = ("fallback_steps", "state", "steps", "stream", "tables", "time")

    def __init__(self, tables: _Tables, world: int, stream: RandomStream) -> None:
        self.tables = tables
        self.stream = stream
        starts, cumulative = tables.starts[world]
        state, (_, time) = starts[_draw(cumulative, stream)]
        self.state: State = state
        self.time: float = time
        self.steps = 0
        self.fallback_steps = 0

    def draw(self, action: str) -> Outcome:
        outcomes, cumulative, fallback = self.tables.draws(self.state, action)
        self.steps += 1
        self.fallback_steps += fallback
        return outcomes[_draw(cumulative, self.stream)] if len(outcomes) > 1 else outcomes[0]

    def change(self, change: Change) -> None:
        self.state = with_change(self.state, change)


class ModelAction:
    """The paper's two-tick action memory around the model's outcomes."""

    __slots__ = ("acting", "keeps", "launch", "left", "memory", "token", "world")

    def __init__(self, world: ModelWorld, token: str) -> None:
        self.world = world
        self.token = token
        self.keeps = world.tables.keepers[token]
        self.launch = world.tables.model.launches.get(token, ())
        self.memory: Status | None = None
        self.acting: Outcome | None = None
        self.left = 0

    def initialise(self) -> None:
        if self.memory is not None and not self.keeps(self.world.state):
            self.memory = None

    def update(self) -> Status:
        memory = self.memory
        if memory is None:
            self.memory = Status.RUNNING
            self.acting = None
            if self.launch:
                self.world.change(self.launch)
            return Status.RUNNING
        if memory != Status.RUNNING:
            return memory
        world = self.world
        acting = self.acting
        if acting is None:
            acting = self.acting = world.draw(self.token)
            self.left = acting.ticks
        world.time += acting.time / acting.ticks
        self.left -= 1
        if self.left == 0:
            if acting.change:
                world.change(acting.change)
            self.memory = acting.result
            self.acting = None
        return self.memory


@dataclass(frozen=True)
class ModelEpisode:
    """An episode's outcome with how much of it ran on the model's fallbacks."""

    outcome: EpisodeOutcome
    steps: int
    fallback_steps: int
    fallback_ends: int


class FittedTask:
    """A task played from a fitted model (:mod:`evobt.tasks.fitted.model`)."""

    def __init__(self, model: FittedModel, path: str = "") -> None:
        self.model = model
        self.path = path
        self.name = f"model:{path}" if path else "model"
        self.vocabulary = model.vocabulary
        self.limits = model.limits
        self.fitted_faults = str(model.source.get("faults", "fitted"))
        self.fault_levels: Mapping[str, str] = {self.fitted_faults: self.fitted_faults}
        self.default_faults = self.fitted_faults
        self.default_pool = model.default_pool
        self._features = model.condition_features
        self._tables = _Tables(model)
        self._machine = machine_tables(model)

    def __getstate__(self) -> dict[str, object]:
        return {key: value for key, value in self.__dict__.items() if key not in ("_tables", "_machine")}

    def __setstate__(self, state: dict[str, object]) -> None:
        self.__dict__.update(state)
        self._tables = _Tables(self.model)
        self._machine = machine_tables(self.model)

    @classmethod
    def from_file(cls, path: str | Path) -> FittedTask:
        return cls(load_model(path), str(path))

    @property
    def pools(self) -> Mapping[str, Pool]:
        return {
            name: pool_from_lists(name, description, [x for x in leaves if x.endswith("?")],
                                  [x for x in leaves if not x.endswith("?")])
            for name, (description, leaves) in self.model.pools.items()
        }

    def noise_free(self, faults: str) -> bool:
        return self.model.noise_free()

    def make_behavior(self, token: str, world: ModelWorld) -> Behavior:
        if token in self._features:
            feature = self._features[token]
            return Condition(lambda: world.state[feature] != 0)
        if token in self.vocabulary.actions:
            return ModelAction(world, token)
        raise KeyError(token)

    def score_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        return self.play(tree, stream).outcome

    def score_episode_on_nodes(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        """The same episode on the readable node engine (what the fast path is checked against)."""
        return self.play(tree, stream, on_nodes=True).outcome

    def play(self, tree: Tree, stream: RandomStream, on_nodes: bool = False,
             compiled: bool | None = None) -> ModelEpisode:
        """One episode: on the compiled loop where it is built and the tree well formed
        (``compiled`` False: the Python behaviors on the flat tree; ``on_nodes``: the node
        engine), the same draws and outcomes whichever."""
        model = self.model
        length = tree_length(tree)
        machine = self._machine if compiled is not False and not on_nodes else None
        program = machine.program(tree) if machine is not None else None
        if compiled and program is None:
            raise ImportError("the compiled fitted-model loop is not built (or the tree is malformed); "
                              "run `make install`")
        flat = None if on_nodes else flat_tree(tree)
        limits = self.limits
        fitness = time = 0.0
        ticks = steps = fallbacks = ends = 0
        completed = True
        worlds = len(model.starts)
        for index in range(worlds):
            if program is not None:
                stream.state, end, spent, used, stepped, fell = MACHINE.play(  # type: ignore[union-attr]
                    machine.tables, *program, index, limits.max_ticks, limits.max_failures,  # type: ignore[union-attr]
                    limits.successes_in_a_row, stream.state)
                state = machine.states[end]  # type: ignore[union-attr]
            else:
                world = ModelWorld(self._tables, index, stream)
                if flat is None:
                    root = build_tree(tree, lambda token, w=world: self.make_behavior(token, w))
                    used = run_episode(root, limits)
                else:
                    used = flat.play([self.make_behavior(token, world) for token in flat.leaves], limits)
                state, spent, stepped, fell = world.state, world.time, world.steps, world.fallback_steps
            facts, fallback = model.facts(state)
            fitness -= (model.length_weight * length + model.time_weight * spent + facts.cost) / worlds
            completed = completed and facts.completed >= 0.5
            time += spent / worlds
            ticks += used
            steps += stepped
            fallbacks += fell
            ends += fallback
        return ModelEpisode(EpisodeOutcome(fitness, completed, time, ticks), steps, fallbacks, ends)
