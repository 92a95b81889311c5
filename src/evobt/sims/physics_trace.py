"""One physics episode of a tree, tick by tick (``evobt trace --sim mujoco|robosuite``).

Episode ``k`` is episode ``k`` of ``evobt transfer``'s physics side: stream ``(seed, k)``,
the cube layouts of the scenario played in turn by the simulator's own ``play``, whose
leaves are watched as they are built. What changed in the world is what the simulator
reports: each action's result as its controller finishes.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from evobt.engine.nodes import Behavior
from evobt.evaluate.trace import layout_title
from evobt.evaluate.trace_record import EpisodeTrace, LeafWatcher, Play, ending_of
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.sims.mujoco.episode import LIMITS
from evobt.tasks.pickplace.episode import cube_layouts

REPORTS_AFTER_THE_EPISODE = ("done", "end")
PhysicsPlay = Callable[[Tree, list[int], RandomStream, Callable[[Any, str], None], Callable[[Behavior], Behavior]],
                       tuple[Any, int]]
"""Plays one layout: (tree, layout, stream, observer, leaf wrapper) to (world, ticks); the
world has ``time`` and ``task_done()``."""


def trace_physics(tree: Tree, scenario: int, faults: str, seed: int, episode: int, play: PhysicsPlay,
                  simulator: str) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` in a physics simulator; completed when every layout is."""
    stream = RandomStream.for_episode(seed, episode)
    plays = []
    for index, layout in enumerate(cube_layouts(scenario)):
        watcher = LeafWatcher(tree)

        def observe(w: Any, label: str, watcher: LeafWatcher = watcher) -> None:
            if label == "start":
                watcher.clock = lambda: w.time
                watcher.begin()
            elif label not in REPORTS_AFTER_THE_EPISODE:
                watcher.event(label)

        w, ticks = play(tree, layout, stream, observe, watcher.watch)
        played = watcher.finish(ticks)
        plays.append(Play(layout_title(scenario, index), {}, played, ending_of([t.root for t in played], LIMITS),
                          w.task_done()))
    note = "what the simulator reported (each action's result); task time in seconds of physics"
    return EpisodeTrace(tree, f"pickplace scenario {scenario} in {simulator}, faults {faults}", faults, seed, episode,
                        tuple(plays), all(play.goal for play in plays), None, note)
