"""The same tree in a physics simulator (evobt's MuJoCo, or robosuite's Tiago) and in the
state machine, measured side by side."""

from __future__ import annotations

from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from evobt.engine.build import build_tree
from evobt.engine.episode import EpisodeLimits, run_episode
from evobt.engine.status import Status
from evobt.evaluate import evaluate
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.sims.mujoco.episode import mujoco_episode
from evobt.stats import wilson_interval
from evobt.tasks.pickplace.behaviors import TwoTickAction, make_behavior
from evobt.tasks.pickplace.episode import cube_layouts
from evobt.tasks.pickplace.faults import FaultLevel, fault_level
from evobt.tasks.pickplace.simulator import PickPlaceWorld


@dataclass
class SideResult:
    """One simulator's measurements: completions, task times, failed actions."""

    completed: list[bool] = field(default_factory=list)
    times: list[float] = field(default_factory=list)
    failures: Counter[str] = field(default_factory=Counter)

    def summary(self) -> dict[str, object]:
        n = len(self.completed)
        done = sum(self.completed)
        finished = [t for t, ok in zip(self.times, self.completed, strict=True) if ok]
        lo, hi = wilson_interval(done, n)
        return {
            "success_rate": done / n if n else 0.0,
            "ci95": [lo, hi],
            "mean_time_s": sum(finished) / len(finished) if finished else None,
            "failures": dict(sorted(self.failures.items())),
        }


class _CountingAction:
    """Wraps a state-machine action to count the transitions that fail."""

    __slots__ = ("action", "failures", "token")

    def __init__(self, action: TwoTickAction, token: str, failures: Counter[str]) -> None:
        self.action = action
        self.token = token
        self.failures = failures

    def initialise(self) -> None:
        self.action.initialise()

    def update(self) -> Status:
        was_running = self.action.memory == Status.RUNNING
        status = self.action.update()
        if was_running and status == Status.FAILURE:
            self.failures[self.token] += 1
        return status


def _state_machine_details(
    tree: Tree, scenario: int, faults: FaultLevel, stream: RandomStream, side: SideResult
) -> None:
    """Task time and failed actions of one state-machine episode (the reference path)."""
    time = 0.0
    layouts = cube_layouts(scenario)
    for layout in layouts:
        w = PickPlaceWorld(layout, faults, stream)

        def leaf(token: str, w: PickPlaceWorld = w):
            behavior = make_behavior(token, w)
            return _CountingAction(behavior, token, side.failures) if isinstance(behavior, TwoTickAction) else behavior

        run_episode(build_tree(tree, leaf), EpisodeLimits())
        time += w.time
    side.times.append(time / len(layouts))


@dataclass(frozen=True)
class TransferReport:
    episodes: int
    physics: SideResult
    state_machine: SideResult
    sim: str = "mujoco"

    def as_dict(self) -> dict[str, object]:
        return {
            self.sim: self.physics.summary(),
            "state_machine": self.state_machine.summary(),
            "episodes": self.episodes,
        }


SIMULATORS = ("mujoco", "robosuite")


def _mujoco_side(tokens: Tree, scenario: int, level: FaultLevel, seed: int, episodes: int,
                 render: Path | None) -> SideResult:
    physics = SideResult()
    filmstrip = None
    if render is not None:
        from evobt.sims.mujoco.render import Filmstrip

        filmstrip = Filmstrip()
    for k in range(episodes):
        observer = filmstrip if k == 0 else None
        outcome = mujoco_episode(tokens, scenario, level, RandomStream.for_episode(seed, k), observer)
        physics.completed.append(outcome.completed)
        physics.times.append(outcome.time)
        physics.failures.update(outcome.failures)
    if filmstrip is not None and render is not None:
        filmstrip.save(render)
    return physics


def _robosuite_side(tokens: Tree, scenario: int, faults: str, seed: int, episodes: int,
                    render: Path | None) -> SideResult:
    """robosuite's episodes, played in its own process (episode 0 filmed when asked)."""
    from evobt.sims.robosuite.task import play_episode

    physics = SideResult()
    for k in range(episodes):
        film = str(render.resolve()) if render is not None and k == 0 else None
        played = play_episode(tokens, scenario, faults, 0.0, RandomStream.for_episode(seed, k), film)
        physics.completed.append(bool(played["completed"]))
        physics.times.append(float(played["time"]))
        physics.failures.update(played["failures"])
    return physics


def transfer(
    tree: Sequence[str],
    *,
    scenario: int = 1,
    faults: str = "deterministic",
    episodes: int = 20,
    seed: int = 0,
    render: Path | None = None,
    sim: str = "mujoco",
) -> TransferReport:
    """Run ``tree`` for ``episodes`` episodes in the state machine and in ``sim`` (one of
    :data:`SIMULATORS`); episode k uses stream (seed, k) in each."""
    tokens = tuple(tree)
    level = fault_level(faults)
    machine = SideResult()
    evaluation = evaluate(tokens, scenario=scenario, faults=level, episodes=episodes, seed=seed)
    machine.completed = list(evaluation.completed)
    for k in range(episodes):
        _state_machine_details(tokens, scenario, level, RandomStream.for_episode(seed, k), machine)
    if sim == "robosuite":
        physics = _robosuite_side(tokens, scenario, faults, seed, episodes, render)
    else:
        physics = _mujoco_side(tokens, scenario, level, seed, episodes, render)
    return TransferReport(episodes, physics, machine, sim)
