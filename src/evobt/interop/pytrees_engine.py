"""Trees as py_trees 2.x behaviour trees, bound to the pick-and-place simulator.

:func:`to_pytrees` builds ``Sequence`` and ``Selector`` composites without memory
(``memory=False``) over leaves that drive the reference's own behavior objects, so the
simulator logic exists once. py_trees calls a leaf's ``initialise`` when it is ticked
while not RUNNING and ``update`` on every tick, exactly the reference leaf's life cycle.

Two engines use it: ``pytrees`` with py_trees' stock composites, and ``pytrees-exact``
with :class:`ReferenceSequence` / :class:`ReferenceSelector`, subclasses that follow the
reference's halting rule to the letter (docs/interop.md compares the three).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Sequence

import py_trees
from py_trees.behaviour import Behaviour
from py_trees.common import Status as PtStatus

from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.evaluate.evaluators import register_evaluator
from evobt.genome.rules import check_well_formed
from evobt.genome.spans import fold_tree
from evobt.genome.tokens import SEQUENCE, Tree
from evobt.tasks.pickplace.behaviors import VOCABULARY, make_behavior
from evobt.tasks.pickplace.scoring import score_episodes
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.simulator import PickPlaceWorld

TO_PYTREES = {Status.RUNNING: PtStatus.RUNNING, Status.SUCCESS: PtStatus.SUCCESS, Status.FAILURE: PtStatus.FAILURE}
FROM_PYTREES = {PtStatus.INVALID: Status.INVALID, **{value: key for key, value in TO_PYTREES.items()}}

LIMITS = EpisodeLimits()

LeafMaker = Callable[[str], Behaviour]


class SimulatorBehaviour(Behaviour):
    """A py_trees leaf that runs one reference behavior (a condition or an action)."""

    def __init__(self, token: str, behavior: Behavior) -> None:
        super().__init__(name=token)
        self.behavior = behavior

    def initialise(self) -> None:
        self.behavior.initialise()

    def update(self) -> PtStatus:
        return TO_PYTREES[self.behavior.update()]


def leaf_factory(world: PickPlaceWorld) -> LeafMaker:
    """``token -> py_trees behaviour`` acting on ``world``."""
    return lambda token: SimulatorBehaviour(token, make_behavior(token, world))


class _ReferenceRule:
    """The reference's tick and halting rule, for a py_trees composite.

    Children are ticked left to right; the composite returns at the first RUNNING or
    decisive child; if that child is not the one it returned at on its previous tick,
    every later child that is not INVALID is stopped. Running out of children records
    the last child. Unlike the stock composites, nothing is reset when the composite
    itself was not RUNNING: the previous child is remembered until the composite is
    stopped with INVALID (py_trees' ``Composite.stop`` then stops all its children).
    """

    children: list[Behaviour]
    current_child: Behaviour | None
    status: PtStatus
    decisive: PtStatus
    exhausted: PtStatus

    def tick(self) -> Iterator[Behaviour]:
        previous = self.current_child
        for position, child in enumerate(self.children):
            yield from child.tick()
            result = child.status
            if result == PtStatus.RUNNING or result == self.decisive:
                self.current_child = child
                if child is not previous:
                    for sibling in itertools.islice(self.children, position + 1, None):
                        if sibling.status != PtStatus.INVALID:
                            sibling.stop(PtStatus.INVALID)
                self.status = result
                yield self  # type: ignore[misc]
                return
        self.current_child = self.children[-1]
        self.status = self.exhausted
        yield self  # type: ignore[misc]


class ReferenceSequence(_ReferenceRule, py_trees.composites.Sequence):
    """A non-memory Sequence with the reference's exact halting rule."""

    decisive = PtStatus.FAILURE
    exhausted = PtStatus.SUCCESS

    def __init__(self, name: str = "Sequence", children: Sequence[Behaviour] | None = None) -> None:
        py_trees.composites.Sequence.__init__(self, name, memory=False, children=children)


class ReferenceSelector(_ReferenceRule, py_trees.composites.Selector):
    """A non-memory Selector (Fallback) with the reference's exact halting rule."""

    decisive = PtStatus.SUCCESS
    exhausted = PtStatus.FAILURE

    def __init__(self, name: str = "Fallback", children: Sequence[Behaviour] | None = None) -> None:
        py_trees.composites.Selector.__init__(self, name, memory=False, children=children)


def _stock_sequence(children: list[Behaviour]) -> Behaviour:
    return py_trees.composites.Sequence("Sequence", memory=False, children=children)


def _stock_selector(children: list[Behaviour]) -> Behaviour:
    return py_trees.composites.Selector("Fallback", memory=False, children=children)


def _exact_sequence(children: list[Behaviour]) -> Behaviour:
    return ReferenceSequence("Sequence", children)


def _exact_selector(children: list[Behaviour]) -> Behaviour:
    return ReferenceSelector("Fallback", children)


def build_pytrees(tree: Sequence[str], leaf: LeafMaker, exact: bool = False) -> Behaviour:
    """The py_trees root of a well-formed token tuple, leaves made by ``leaf(token)``."""
    make_sequence, make_selector = (_exact_sequence, _exact_selector) if exact else (_stock_sequence, _stock_selector)
    return fold_tree(
        tree, leaf, lambda kind, children: make_sequence(children) if kind == SEQUENCE else make_selector(children)
    )


def to_pytrees(tree: Sequence[str], world: PickPlaceWorld, exact: bool = False) -> Behaviour:
    """The tree as a py_trees 2.x root whose leaves act on ``world``.

    ``exact`` picks the reference-rule composites instead of py_trees' stock ones.
    """
    tokens = tuple(tree)
    check_well_formed(tokens, VOCABULARY)
    return build_pytrees(tokens, leaf_factory(world), exact)


class _PytreesRoot:
    """A py_trees root seen as an evobt root node, for the reference episode loop."""

    def __init__(self, root: Behaviour) -> None:
        self.root = root
        self.status = Status.INVALID

    def tick(self) -> Status:
        self.root.tick_once()
        self.status = FROM_PYTREES[self.root.status]
        return self.status

    def halt(self) -> None:
        self.root.stop(PtStatus.INVALID)
        self.status = Status.INVALID


def play(tree: Tree, world: PickPlaceWorld, exact: bool = False, limits: EpisodeLimits = LIMITS) -> int:
    """Run one episode of ``tree`` in py_trees on ``world``; return the ticks used."""
    return run_episode(_PytreesRoot(build_pytrees(tree, leaf_factory(world), exact)), limits)


class PytreesEvaluator:
    """The ``pytrees`` engine: py_trees 2.x stock non-memory Sequence and Selector."""

    name = "pytrees"
    exact = False

    def score(
        self, tree: Tree, settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
    ) -> tuple[list[float], list[bool]]:
        return score_episodes(tree, settings, seed, episodes, lambda world: play(tree, world, self.exact))


class ExactPytreesEvaluator(PytreesEvaluator):
    """The ``pytrees-exact`` engine: py_trees with the reference-rule composites."""

    name = "pytrees-exact"
    exact = True


register_evaluator(PytreesEvaluator.name, PytreesEvaluator)
register_evaluator(ExactPytreesEvaluator.name, ExactPytreesEvaluator)
