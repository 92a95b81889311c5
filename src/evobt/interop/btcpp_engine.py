"""Running exported trees in BehaviorTree.CPP v4 itself (through ``behaviortreepy``).

The tree is the XML of :func:`evobt.export.btcpp.to_btcpp_xml`, parsed and ticked by
BT.CPP's own ``ReactiveSequence`` and ``ReactiveFallback``. Every leaf of the vocabulary
is registered in the factory under its node ID; its callbacks drive the very behavior
objects of the reference (:func:`evobt.tasks.pickplace.behaviors.make_behavior`) on the
same :class:`PickPlaceWorld`, one behavior per node instance (keyed by the node's uid),
so the simulator logic exists once.

BT.CPP's life cycle maps onto the reference leaf: a node that is not RUNNING is IDLE in
BT.CPP and gets ``onStart`` (the behavior's ``initialise`` then ``update``); a RUNNING
node gets ``onRunning`` (``update`` only); a halt only makes it IDLE, and the behavior's
memory survives, as in the reference. See docs/interop.md for where the control nodes
differ and why it does not change any score.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import behaviortreepy as bt

from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.evaluate.evaluators import register_evaluator
from evobt.export.btcpp import NodeIds, to_btcpp_xml
from evobt.genome.tokens import Tree, Vocabulary
from evobt.tasks.pickplace.behaviors import VOCABULARY, make_behavior
from evobt.tasks.pickplace.scoring import score_episodes
from evobt.tasks.pickplace.settings import PickPlaceSettings
from evobt.tasks.pickplace.simulator import PickPlaceWorld

TO_BTCPP = {
    Status.RUNNING: bt.NodeStatus.RUNNING,
    Status.SUCCESS: bt.NodeStatus.SUCCESS,
    Status.FAILURE: bt.NodeStatus.FAILURE,
}
FROM_BTCPP = {value: key for key, value in TO_BTCPP.items()}
LIMITS = EpisodeLimits()


class _TreeRoot:
    """A BT.CPP tree seen as an evobt root node, so the reference episode loop runs it."""

    def __init__(self, tree: bt.Tree) -> None:
        self.tree = tree
        self.status = Status.INVALID

    def tick(self) -> Status:
        self.status = FROM_BTCPP[self.tree.tick_exactly_once()]
        return self.status

    def halt(self) -> None:
        self.tree.halt_tree()
        self.status = Status.INVALID


class BtcppRunner:
    """A BT.CPP factory whose leaves act on the world of the episode being played."""

    def __init__(self, vocabulary: Vocabulary = VOCABULARY) -> None:
        self.factory = bt.BehaviorTreeFactory()
        self.world: PickPlaceWorld | None = None
        self.behaviors: dict[int, Behavior] = {}
        ids = NodeIds.of(vocabulary)
        for token in vocabulary.conditions:
            self.factory.register_simple_condition(ids.id_of(token), self._on_start(token))
        for token in vocabulary.actions:
            self.factory.register_simple_stateful_action(
                ids.id_of(token), self._on_start(token), self._on_running(token), None
            )

    def _behavior(self, node: bt.TreeNode, token: str) -> Behavior:
        uid = node.uid()
        behavior = self.behaviors.get(uid)
        if behavior is None:
            assert self.world is not None, "a tree was ticked outside play()"
            behavior = self.behaviors[uid] = make_behavior(token, self.world)
        return behavior

    def _on_start(self, token: str) -> Callable[[bt.TreeNode], bt.NodeStatus]:
        def on_start(node: bt.TreeNode) -> bt.NodeStatus:
            behavior = self._behavior(node, token)
            behavior.initialise()
            return TO_BTCPP[behavior.update()]

        return on_start

    def _on_running(self, token: str) -> Callable[[bt.TreeNode], bt.NodeStatus]:
        def on_running(node: bt.TreeNode) -> bt.NodeStatus:
            return TO_BTCPP[self._behavior(node, token).update()]

        return on_running

    def play(self, xml: str, world: PickPlaceWorld, limits: EpisodeLimits = LIMITS) -> int:
        """Run one episode of the tree in ``xml`` on ``world``; return the ticks used."""
        self.world = world
        self.behaviors = {}
        try:
            return run_episode(_TreeRoot(self.factory.create_tree_from_text(xml)), limits)
        finally:
            self.world = None


class BtcppEvaluator:
    """The ``btcpp`` engine: scores trees by running their XML in BehaviorTree.CPP."""

    name = "btcpp"

    def __init__(self) -> None:
        self.runner = BtcppRunner()

    def score(
        self, tree: Tree, settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
    ) -> tuple[list[float], list[bool]]:
        xml = to_btcpp_xml(tree)
        return score_episodes(tree, settings, seed, episodes, lambda world: self.runner.play(xml, world))


register_evaluator(BtcppEvaluator.name, BtcppEvaluator)
