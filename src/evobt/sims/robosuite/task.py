"""Pick-and-place on robosuite's Tiago as a task of the Task API (``--task robosuite``).

The vocabulary, pools, scenarios, fault levels and planning model are the MuJoCo task's
(:class:`~evobt.sims.mujoco.task.MujocoTask`), and so is the fitness, read from
robosuite's physics. Each episode is played in robosuite's own interpreter behind a
process boundary (:mod:`.link`): the request carries the tree, the scenario, the level and
the episode's random stream, so episode ``k`` is the same for every tree, in every
process. The task object holds only its scenario and delta, so it pickles and reaches a
run's workers and Ray tasks, each of which starts its own robosuite process.
"""

from __future__ import annotations

from typing import Any

from evobt.evaluate.trace_record import EpisodeTrace, trace_from_data
from evobt.genome.tokens import Tree
from evobt.rng import RandomStream
from evobt.sims.mujoco.task import MujocoTask
from evobt.sims.robosuite.link import shared_link
from evobt.tasks.base import EpisodeOutcome


def play_episode(tree: Tree, scenario: int, faults: str, delta: float, stream: RandomStream,
                 film: str | None = None) -> dict[str, Any]:
    """One robosuite episode's outcome (fitness, completed, time, ticks, failures, injected);
    with ``film``, its key frames are saved to that PNG file."""
    fields: dict[str, Any] = {"tree": list(tree), "scenario": scenario, "faults": faults, "delta": delta,
                              "state": stream.state}
    if film is None:
        return shared_link().request(op="episode", **fields)
    return shared_link().request(op="filmstrip", path=film, **fields)


def trace_robosuite(tree: Tree, scenario: int, faults: str, seed: int, episode: int) -> EpisodeTrace:
    """Episode ``episode`` of ``seed`` in robosuite, tick by tick (``evobt trace --sim robosuite``):
    episode ``k`` of ``evobt transfer --sim robosuite``'s."""
    data = shared_link().request(op="trace", tree=list(tree), scenario=scenario, faults=faults, seed=seed,
                                 episode=episode)
    return trace_from_data(data)


class RobosuiteTask(MujocoTask):
    """Mobile pick-and-place with robosuite's Tiago, for one scenario (1 to 3) and delta."""

    name = "robosuite"

    def score_episode(self, tree: Tree, faults: str, stream: RandomStream) -> EpisodeOutcome:
        if faults not in self.fault_levels:
            raise KeyError(faults)
        played = play_episode(tree, self.scenario, faults, self.delta, stream)
        return EpisodeOutcome(float(played["fitness"]), bool(played["completed"]), float(played["time"]),
                              int(played["ticks"]))
