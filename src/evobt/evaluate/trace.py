"""Episode K of a task, tick by tick, exactly as scoring plays it.

Episode ``k`` draws from the stream of ``(seed, k)`` and runs the same code as scoring
(the paper's task through its reference engine in ``tasks/pickplace``, a
:class:`~evobt.tasks.base.SimulatorTask` through the readable engine in ``engine/``), so
its outcome is the scored one; the leaves are watched by a
:class:`~evobt.evaluate.trace_record.LeafWatcher`.

What changed in the world: the paper's task shows its world state (robot pose, head,
arm, cubes, flags); another task shows the conditions of its vocabulary that changed
value, each condition asked after every tick (the stream's state is put back after
asking, so asking draws nothing).
"""

from __future__ import annotations

from typing import Any

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.evaluate.trace_record import EpisodeTrace, LeafWatcher, Play, Snapshot, ending_of
from evobt.genome.tokens import Tree, tree_length
from evobt.rng import RandomStream
from evobt.tasks.base import SimulatorTask, Task
from evobt.tasks.pickplace import world as geometry
from evobt.tasks.pickplace.behaviors import make_behavior
from evobt.tasks.pickplace.episode import cube_layouts, score_episode
from evobt.tasks.pickplace.fitness import episode_cost
from evobt.tasks.pickplace.simulator import HEAD_UP, NO_CUBE, PickPlaceWorld
from evobt.tasks.pickplace.task import PickPlaceTask

ARM_NAMES = ("stretched", "tucked", "up", "down", "pick", "place")


# ----- the paper's task, through its reference engine -----


def _yes(value: bool) -> str:
    return "yes" if value else "no"


def _cube(w: PickPlaceWorld, cube: int) -> str:
    if w.held == cube:
        return "held"
    if w.cube_at_goal(cube):
        return "at goal"
    x, y, z = w.cubes[cube]
    return f"({x:.2f}, {y:.2f}, {z:.2f})"


def pickplace_state(w: PickPlaceWorld) -> dict[str, str]:
    """The state-machine world as a person reads it (the task's time is the tick's clock)."""
    state = {
        "pose": geometry.POSE_NAMES[w.pose] if w.pose >= 0 else f"between poses at ({w.x:.2f}, {w.y:.2f})",
        "localised": _yes(w.localised),
        "head": "up" if w.head == HEAD_UP else "down",
        "arm": ARM_NAMES[w.arm],
        "holding": f"cube{w.held}" if w.held != NO_CUBE else "nothing",
    }
    state.update({f"cube{cube}": _cube(w, cube) for cube in range(len(w.cubes))})
    visited = [str(table) for table, seen in enumerate(w.visited) if seen]
    state["tables visited"] = ", ".join(visited) or "none"
    state["manipulating"] = _yes(w.manipulating)
    state["moving"] = _yes(w.moving)
    return state


def layout_title(scenario: int, index: int) -> str:
    """Names a play of a multi-layout scenario (scenario 2: the cube at one of three tables)."""
    layouts = cube_layouts(scenario)
    if len(layouts) == 1:
        return ""
    tables = " and ".join(f"pick table {spawn}" for spawn in layouts[index])
    return f"layout {index + 1} of {len(layouts)}: the cube on {tables}"


def trace_pickplace(tree: Tree, task: PickPlaceTask, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` in the paper's task, through its reference engine."""
    level = task.fault_levels[faults]
    plays: list[Play] = []
    length = tree_length(tree)

    def run(w: PickPlaceWorld) -> int:
        watcher = LeafWatcher(tree, lambda: pickplace_state(w), lambda: w.time)
        watcher.begin()
        limits = EpisodeLimits()
        ticks = run_episode(build_tree(tree, lambda token: watcher.watch(make_behavior(token, w))), limits)
        played = watcher.finish(ticks)
        plays.append(Play(
            layout_title(task.scenario, len(plays)), watcher.start, played,
            ending_of([tick.root for tick in played], limits), w.task_done(), -episode_cost(w, length, task.delta),
        ))
        return ticks

    outcome = score_episode(tree, task.scenario, level, task.delta, RandomStream.for_episode(seed, episode), run)
    setting = f"pickplace scenario {task.scenario}, faults {faults}, delta {task.delta:g}"
    note = "world state after each tick (task time in seconds)"
    return EpisodeTrace(tree, setting, faults, seed, episode, tuple(plays), outcome.completed, outcome.fitness, note)


# ----- any simulator task, through the readable engine -----


def traceable(task: Task) -> SimulatorTask:
    """``task`` if its episodes are the readable engine's (a SimulatorTask that keeps its
    ``score_episode``), so a trace plays the very episode scoring plays."""
    if not isinstance(task, SimulatorTask):
        raise EvobtError(
            f"task {task.name!r} scores its own episodes (it is no SimulatorTask), so its leaves cannot be watched"
        )
    if type(task).score_episode is not SimulatorTask.score_episode:
        raise EvobtError(
            f"task {task.name!r} overrides score_episode, so a traced episode might not be the scored one"
        )
    return task


def _conditions_snapshot(task: SimulatorTask, world: Any, stream: RandomStream) -> Snapshot:
    probes = {name: task.make_behavior(name, world) for name in task.vocabulary.conditions}

    def snapshot() -> dict[str, str]:
        state = stream.state
        values = {}
        for name, probe in probes.items():
            probe.initialise()
            values[name] = "true" if probe.update() == Status.SUCCESS else "false"
        stream.state = state
        return values

    return snapshot


def trace_task(task: Task, tree: Tree, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` of a simulator task at fault level ``faults``."""
    simulator = traceable(task)
    stream = RandomStream.for_episode(seed, episode)
    world = simulator.reset(simulator.fault_levels[faults], stream)
    watcher = LeafWatcher(tree, _conditions_snapshot(simulator, world, stream))
    watcher.begin()
    ticks = run_episode(build_tree(tree, lambda token: watcher.watch(simulator.make_behavior(token, world))),
                        simulator.limits)
    played = watcher.finish(ticks)
    outcome = simulator.outcome(world, tree, ticks)
    play = Play("", watcher.start, played, ending_of([tick.root for tick in played], simulator.limits),
                bool(outcome.completed), float(outcome.fitness))
    scored = simulator.score_episode(tree, faults, RandomStream.for_episode(seed, episode))
    warnings = ()
    if (float(scored.fitness), bool(scored.completed)) != (float(outcome.fitness), bool(outcome.completed)):
        warnings = (
            f"asking the conditions changed this episode: scored, it gives fitness {float(scored.fitness):g} "
            f"(completed: {_yes(bool(scored.completed))}); the task's conditions change its world",
        )
    note = "the conditions of the task's vocabulary that changed value (each asked after every tick)"
    return EpisodeTrace(tree, f"{task.name}, faults {faults}", faults, seed, episode, (play,), bool(outcome.completed),
                        float(outcome.fitness), note, warnings)


def trace_episode(tree: Tree, task: Task, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed``, exactly as ``evobt evaluate`` scores it, tick by tick."""
    if faults not in task.fault_levels:
        known = ", ".join(task.fault_levels)
        raise EvobtError(f"unknown fault level {faults!r} of task {task.name}; known levels: {known}")
    if isinstance(task, PickPlaceTask):
        return trace_pickplace(tree, task, faults, seed, episode)
    return trace_task(task, tree, faults, seed, episode)
