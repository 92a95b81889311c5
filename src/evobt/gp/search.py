"""The interface every search offers, and the choice of one by name.

A search evolves trees with one batch scorer and knows trees and numbers only. Run
folders (:mod:`evobt.learn`), experiments and benchmarks drive any search through this
interface: :meth:`Search.start`, then :meth:`Search.step` until :meth:`Search.finished`,
then :meth:`Search.conclude` for the tree the run reports. A search's state goes into a
checkpoint through :meth:`Search.save` and comes back through :meth:`Search.load`; the
fitness cache is saved apart, whole only for the genomes :meth:`Search.live_trees` names
and those :meth:`Search.may_return` lets come back.
:func:`evobt.gp.searches.make_search` picks a search by the name in the configuration.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any, Protocol

from evobt.genome.tokens import Tree
from evobt.gp.cache import BatchScorer, FitnessCache
from evobt.gp.config import LearnConfig
from evobt.rng import RandomStream

Clock = Callable[[], float]


@dataclass(frozen=True)
class GenerationRecord:
    """One row of ``log.csv``."""

    generation: int
    episodes: int
    best_fitness: float
    mean_fitness: float
    best_length: int
    wall_s: float = field(compare=False)


@dataclass
class SearchState:
    """What every search keeps: the generation, the random stream, the fitness cache,
    the records not yet written, and the search's own state in ``extra``."""

    generation: int
    rng: RandomStream
    cache: FitnessCache
    records: list[GenerationRecord]
    best_tree: Tree
    best_fitness: float
    extra: Any = None


@dataclass(frozen=True)
class Conclusion:
    """The tree a run reports, with the estimate behind its fitness.

    ``episodes`` is the number of episodes the estimate rests on, and ``interval`` a
    95 % interval of the mean (None when the estimate is the search's own running mean,
    as in the paper's GP). ``extra_episodes`` counts episodes spent after evolution
    (final selection, simplification, confirmation).
    """

    tree: Tree
    fitness: float
    episodes: int
    interval: tuple[float, float] | None = None
    success_rate: float | None = None
    success_interval: tuple[float, float] | None = None
    extra_episodes: int = 0
    stages: dict[str, Any] = field(default_factory=dict)


class Search(Protocol):
    """One search algorithm for one configuration and one batch scorer."""

    name: str
    scorer: BatchScorer

    def start(self, clock: Clock) -> SearchState:
        """Generation 0."""
        ...

    def step(self, state: SearchState, clock: Clock) -> None:
        """Advance ``state`` by one generation and append its record."""
        ...

    def finished(self, state: SearchState) -> bool:
        ...

    def stop_reason(self, state: SearchState) -> str:
        """Why :meth:`finished` holds, for ``meta.json``."""
        ...

    def conclude(
        self,
        state: SearchState,
        report: Callable[[str], None] | None = None,
        out_of_time: Callable[[], bool] = lambda: False,
    ) -> Conclusion:
        """The tree the run reports (may score more episodes; never changes ``state``);
        ``report`` hears a few words at each stage; a stage that can be cut short (polishing)
        starts no more work once ``out_of_time()`` holds."""
        ...

    def describe(self, state: SearchState) -> str:
        """A few words for the progress bar: the stage and the best tree's estimate."""
        ...

    def save(self, state: SearchState) -> dict[str, Any]:
        """The search's own state as JSON-ready data (the cache and stream are saved apart)."""
        ...

    def load(self, data: dict[str, Any], generation: int, rng: RandomStream, cache: FitnessCache) -> SearchState:
        """The state :meth:`save` described, around a restored cache and stream."""
        ...

    def live_trees(self, state: SearchState) -> list[Tree]:
        """The genomes whose cache entries the search may still read (those it holds)."""
        ...

    def may_return(self, genomes: Iterable[Tree]) -> list[Tree]:
        """Those of ``genomes`` that may be scored or read again once they have left the
        search. Of any other genome that has left, only that it was scored matters."""
        ...


def reached_end(config: LearnConfig, state: SearchState) -> bool:
    """The stopping rules every search shares: generations, episode budget, target fitness."""
    budget = config.episode_budget
    return (
        state.generation >= config.generations - 1
        or (budget > 0 and state.cache.episodes >= budget)
        or state.best_fitness >= config.target_fitness
    )


def stop_reason(config: LearnConfig, state: SearchState) -> str:
    """Why :func:`reached_end` holds, for ``meta.json``."""
    if state.best_fitness >= config.target_fitness:
        return "target fitness reached"
    budget = config.episode_budget
    if budget > 0 and state.cache.episodes >= budget:
        return "episode budget spent"
    return "generations done"
