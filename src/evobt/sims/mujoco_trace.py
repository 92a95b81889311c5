"""One MuJoCo episode of a tree, tick by tick (``evobt trace --sim mujoco``)."""

from __future__ import annotations

from evobt.evaluate.trace_record import EpisodeTrace
from evobt.genome.tokens import Tree
from evobt.sims.mujoco.episode import play_mujoco
from evobt.sims.physics_trace import trace_physics
from evobt.tasks.pickplace.faults import fault_level


def trace_mujoco(tree: Tree, scenario: int, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` in MuJoCo physics (:func:`~evobt.sims.physics_trace.trace_physics`)."""
    level = fault_level(faults)
    return trace_physics(tree, scenario, faults, seed, episode,
                         lambda t, layout, stream, observe, wrap: play_mujoco(t, layout, level, stream, observe, wrap),
                         "MuJoCo")
