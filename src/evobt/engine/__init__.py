"""The tick engine: reactive control nodes, leaves, the episode loop, and its fast path
(:mod:`evobt.engine.flat`: trees flattened once, a compiled tick loop)."""

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.leaves import CheckedAction, Condition, InstantAction, TwoTickAction
from evobt.engine.nodes import Behavior, ControlNode, Fallback, Leaf, Node, Sequence
from evobt.engine.status import Status

__all__ = [
    "Behavior",
    "CheckedAction",
    "Condition",
    "ControlNode",
    "EpisodeLimits",
    "Fallback",
    "InstantAction",
    "Leaf",
    "Node",
    "Sequence",
    "Status",
    "TwoTickAction",
    "build_tree",
    "run_episode",
]
