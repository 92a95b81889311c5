"""``evobt trace --sim mujoco``: episode K in MuJoCo is episode K of ``evobt transfer``'s MuJoCo side."""

from __future__ import annotations

import os

import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is first imported
pytest.importorskip("mujoco")

from evobt.engine.status import Status  # noqa: E402
from evobt.genome import read_tree  # noqa: E402
from evobt.rng import RandomStream  # noqa: E402
from evobt.sims.mujoco.episode import LIMITS, mujoco_episode  # noqa: E402
from evobt.sims.mujoco_trace import trace_mujoco  # noqa: E402
from evobt.tasks.pickplace.behaviors import VOCABULARY  # noqa: E402
from evobt.tasks.pickplace.faults import fault_level  # noqa: E402
from support import run_cli  # noqa: E402


@pytest.mark.parametrize(("tree", "scenario"), [("s( down pick )", 1), ("s( up down pick )", 2)])
def test_the_traced_mujoco_episode_is_the_transferred_one(tree: str, scenario: int) -> None:
    tokens = read_tree(tree, VOCABULARY)
    trace = trace_mujoco(tokens, scenario, "stoch3", 3, 1)
    outcome = mujoco_episode(tokens, scenario, fault_level("stoch3"), RandomStream.for_episode(3, 1))
    assert trace.completed == outcome.completed
    assert sum(len(play.ticks) for play in trace.plays) == outcome.ticks
    failed_picks = sum(event == "pick: failed" for play in trace.plays for tick in play.ticks for event in tick.events)
    assert failed_picks == outcome.failures["pick"]
    for play in trace.plays:
        assert (play.ending.reason, play.ending.limits) == ("failures", LIMITS)
        assert sum(tick.root == Status.FAILURE for tick in play.ticks) == LIMITS.max_failures
        clocks = [tick.clock for tick in play.ticks]
        assert clocks == sorted(clocks) and clocks[-1] > 0


def test_the_command_plays_in_mujoco() -> None:
    code, err = run_cli("trace", "s( down pick )", "--episode", "0", "--sim", "mujoco")
    assert code == 0, err
