"""One MuJoCo episode of a tree, tick by tick (``evobt trace --sim mujoco``).

Episode ``k`` is episode ``k`` of ``evobt transfer``'s MuJoCo side: stream ``(seed, k)``,
the cube layouts of the scenario played in turn by :func:`~evobt.sims.mujoco.episode.play_mujoco`,
whose leaves are watched as they are built. What changed in the world is what the
simulator reports: each action's result as its controller finishes.
"""

from __future__ import annotations

from evobt.evaluate.trace import layout_title
from evobt.evaluate.trace_record import EpisodeTrace, LeafWatcher, Play, ending_of
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.sims.mujoco.episode import LIMITS, play_mujoco
from evobt.sims.mujoco.world import MujocoWorld
from evobt.tasks.pickplace.episode import cube_layouts
from evobt.tasks.pickplace.faults import fault_level

REPORTS_AFTER_THE_EPISODE = ("done", "end")


def trace_mujoco(tree: Tree, scenario: int, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` in MuJoCo physics; completed when every layout is."""
    level = fault_level(faults)
    stream = RandomStream.for_episode(seed, episode)
    plays = []
    for index, layout in enumerate(cube_layouts(scenario)):
        watcher = LeafWatcher(tree)

        def observe(w: MujocoWorld, label: str, watcher: LeafWatcher = watcher) -> None:
            if label == "start":
                watcher.clock = lambda: w.time
                watcher.begin()
            elif label not in REPORTS_AFTER_THE_EPISODE:
                watcher.event(label)

        w, ticks = play_mujoco(tree, layout, level, stream, observe, watcher.watch)
        played = watcher.finish(ticks)
        plays.append(Play(layout_title(scenario, index), {}, played, ending_of([t.root for t in played], LIMITS),
                          w.task_done()))
    note = "what the simulator reported (each action's result); task time in seconds of physics"
    return EpisodeTrace(tree, f"pickplace scenario {scenario} in MuJoCo, faults {faults}", faults, seed, episode,
                        tuple(plays), all(play.goal for play in plays), None, note)
