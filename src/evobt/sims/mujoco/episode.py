"""One MuJoCo episode of a tree, driven by evobt's own tick engine."""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.nodes import Behavior
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.sims.mujoco.behaviors import make_behavior
from evobt.sims.mujoco.world import MujocoWorld
from evobt.tasks.pickplace.episode import cube_layouts
from evobt.tasks.pickplace.faults import FaultLevel

LIMITS = EpisodeLimits(max_ticks=400, max_failures=5, successes_in_a_row=2)
"""Each tick lets up to a second of physics pass, so a task needs far more ticks than
the state machine's 60; the failure and success limits are the state machine's."""


@dataclass(frozen=True)
class MujocoOutcome:
    completed: bool
    time: float
    ticks: int
    failures: dict[str, int] = field(default_factory=dict)
    injected: tuple[str, ...] = ()


Observer = Callable[[MujocoWorld, str], None]
LeafWrapper = Callable[[Behavior], Behavior]
"""Wraps each leaf's behavior as the tree is built, in token order (``evobt trace`` watches leaves so)."""


def play_mujoco(
    tree: Tree,
    layout: list[int],
    faults: FaultLevel,
    stream: RandomStream,
    observer: Observer | None = None,
    wrap_leaf: LeafWrapper | None = None,
) -> tuple[MujocoWorld, int]:
    """Run ``tree`` once in a fresh physics world; the final world and the ticks used."""
    w = MujocoWorld(layout, faults, stream)
    if observer is not None:
        w.observer = lambda label: observer(w, label)
        observer(w, "start")

    def leaf(token: str) -> Behavior:
        behavior = make_behavior(token, w)
        return behavior if wrap_leaf is None else wrap_leaf(behavior)

    root = build_tree(tree, leaf)
    ticks = run_episode(root, LIMITS)
    if observer is not None:
        observer(w, "done" if w.task_done() else "end")
    return w, ticks


def mujoco_episode(
    tree: Tree, scenario: int, faults: FaultLevel, stream: RandomStream, observer: Observer | None = None
) -> MujocoOutcome:
    """Completion, task time and failed actions of one episode (scenario 2: all three layouts)."""
    completed = True
    time = 0.0
    ticks = 0
    failures: Counter[str] = Counter()
    injected: list[str] = []
    layouts = cube_layouts(scenario)
    for layout in layouts:
        w, used = play_mujoco(tree, layout, faults, stream, observer)
        completed = completed and w.task_done()
        time += w.time
        ticks += used
        failures.update(w.failures)
        injected.extend(w.faults.injected)
    return MujocoOutcome(completed, time / len(layouts), ticks, dict(failures), tuple(injected))
