"""What each experiment compares: its conditions, as configuration overrides.

Every run of an experiment is a learning run whose seed is derived from the experiment
seed, the condition's name and the run's index, so a run's result never depends on
which executor ran it, on how many jobs ran at once, or on the order they finished.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from evobt.errors import EvobtError
from evobt.rng import MAX_SEED
from evobt.tasks.base import Task
from evobt.tasks.bricks.clutter import SOLVED_TREE as CLUTTER_SOLVED
from evobt.tasks.bricks.task import SOLVED_TREE as BRICKS_SOLVED
from evobt.tasks.chores.assembly import AssemblyTask
from evobt.tasks.chores.dishes import SOLVED_TREE as DISHES_SOLVED
from evobt.tasks.chores.restock import SOLVED_TREE as RESTOCK_SOLVED
from evobt.tasks.courier import SOLVED_TREE as COURIER_SOLVED
from evobt.tasks.microwave import SOLVED_TREE as MICROWAVE_SOLVED
from evobt.tasks.pickplace.pools import pool


@dataclass(frozen=True)
class Condition:
    name: str
    label: str
    overrides: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class Target:
    """A learning problem with an expert's hand-written tree to match or beat."""

    name: str
    label: str
    settings: dict[str, Any]
    expert: str


@dataclass(frozen=True)
class Method:
    """A way of learning, as configuration overrides (a search, or planning then a search)."""

    name: str
    label: str
    overrides: dict[str, Any]


@dataclass(frozen=True)
class Comparison:
    """Methods side by side on targets: condition ``METHOD-TARGET`` runs one on the other
    (the target's settings win), every method on the same seeds."""

    targets: tuple[Target, ...]
    methods: tuple[Method, ...]
    plans: bool = False
    """The report also scores the planner's tree alone, on each run's fresh episodes."""
    plans_from: str = ""
    """The method whose runs' plan is scored alone (its configuration says how it plans);
    empty: the first method."""
    detailed: str = ""
    """A detailed simulator (a task name, such as ``mujoco``) the report also plays every best tree in."""
    tidiness: int = 0
    """When above 0, the report also says of every best tree whether a reader would strike
    something out, judged on this many common fresh episodes (:mod:`evobt.experiments.tidiness`)."""
    detailed_episodes: int = 20

    def conditions(self) -> tuple[Condition, ...]:
        return tuple(
            Condition(f"{method.name}-{target.name}", f"{target.label}, {method.label}",
                      {**method.overrides, **target.settings})
            for target in self.targets
            for method in self.methods
        )


def with_methods(comparison: Comparison, names: Sequence[str]) -> Comparison:
    """The comparison on the methods named only (refused in one line if one is not its own)."""
    return replace(comparison, methods=_chosen(comparison.methods, names, "method"))


def with_targets(comparison: Comparison, names: Sequence[str]) -> Comparison:
    """The comparison on the targets named only (refused in one line if one is not its own)."""
    return replace(comparison, targets=_chosen(comparison.targets, names, "target"))


def _chosen(items: tuple[Any, ...], names: Sequence[str], kind: str) -> tuple[Any, ...]:
    known = [item.name for item in items]
    unknown = [name for name in names if name not in known]
    if unknown:
        raise EvobtError(f"unknown {kind} {unknown[0]!r}; this experiment's {kind}s: {', '.join(known)}")
    return tuple(item for item in items if item.name in names)


@dataclass(frozen=True)
class Experiment:
    """A set of conditions learnt side by side, with what the report measures."""

    name: str
    title: str
    conditions: tuple[Condition, ...]
    threshold: float | None
    """Fitness a run must reach for 'episodes to threshold' (stated in the report); None: no such column."""
    task: str = "pickplace"
    comparison: Comparison | None = None
    """Set when the experiment compares methods against expert trees: its conditions set
    their own preset (``--preset`` does not apply) and its report is the comparison's."""

    @property
    def compares_searches(self) -> bool:
        return self.comparison is not None


FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
FIG1_SAFE = "f( task_done? s( localise up f( have_block? s( tuck move_pick_s ) ) down pick move_place_s place ) )"
TABLE_SEARCH = (
    "f( task_done? s( localise f( have_block? s( f( table0_visited? s( up tuck move_pick0 down pick ) ) "
    "f( table1_visited? s( up tuck move_pick1 down pick ) ) f( table2_visited? s( up tuck move_pick2 down pick ) ) "
    ") ) up move_place down place ) )"
)
THREE_CUBES = TABLE_SEARCH.replace("table0_visited?", "cube0_placed?").replace(
    "table1_visited?", "cube1_placed?"
).replace("table2_visited?", "cube2_placed?")

TARGETS: tuple[Target, ...] = (
    Target("s1-deterministic", "scenario 1, deterministic", {"scenario": 1, "faults": "deterministic"}, FIG1),
    Target("s1-stoch3", "scenario 1, stoch3", {"scenario": 1, "faults": "stoch3"}, FIG1),
    Target("s1-stoch4", "scenario 1, stoch4", {"scenario": 1, "faults": "stoch4"}, FIG1),
    Target(
        "s1-safety150", "scenario 1, safety, delta 150",
        {"scenario": 1, "faults": "safety", "delta": 150.0, "pool": "scenario1-safety"}, FIG1_SAFE,
    ),
    Target("s2-stoch3", "scenario 2, stoch3", {"scenario": 2, "faults": "stoch3"}, TABLE_SEARCH),
    Target("s3-deterministic", "scenario 3, deterministic", {"scenario": 3, "faults": "deterministic"}, THREE_CUBES),
    Target("s3-stoch3", "scenario 3, stoch3", {"scenario": 3, "faults": "stoch3"}, THREE_CUBES),
)
"""The seven conditions on which evobt's search is measured against the paper's GP."""
_PLAN = {"preset": "racing", "start_from_plan": True}
_POLISH = {**_PLAN, "polish_edits": 20, "simplify": False}
_BRANCHES = {**_POLISH, "polish_branches": True, "polish_quick_screen": 100, "polish_share": 0.6}
SEARCH_METHODS: tuple[Method, ...] = (
    Method("paper", "paper", {"preset": "paper"}),
    Method("racing", "racing", {"preset": "racing"}),
    Method("plan-racing", "racing from the plan", _PLAN),
    Method("plan-racing-polish", "racing from the plan, polished", _POLISH),
    Method("plan-racing-polish-branches", "racing from the plan, polished with branches", _BRANCHES),
    Method("default-0.1.0", "the default of evobt 0.1.0", {"preset": "plan-alternatives-racing-polish-branches"}),
    Method("default", "default", {"preset": "default"}),
)
"""The paper's GP, then the default search's design step by step (each its switches over
``racing``), the default of evobt 0.1.0, and the default: the plan of the four middle ones
tries only the first uncertain action (``plan_alternatives`` false)."""
SEARCHES = Comparison(TARGETS, SEARCH_METHODS, tidiness=20_000)


BRICKS_CLUTTER_BUDGET = 500_000
"""Episodes of a bricks-clutter run: its simulator is Python, about 3000 episodes/s."""
PLANNING_TARGETS: tuple[Target, ...] = (
    *(target for target in TARGETS if target.name in ("s1-stoch3", "s3-deterministic", "s3-stoch3")),
    Target("bricks-noisy", "bricks, noisy", {"task": "bricks", "faults": "noisy"}, BRICKS_SOLVED),
    Target("bricks-clutter-noisy", "bricks-clutter, noisy",
           {"task": "bricks-clutter", "faults": "noisy", "episode_budget": BRICKS_CLUTTER_BUDGET}, CLUTTER_SOLVED),
    Target("bricks-clutter-hard", "bricks-clutter, hard",
           {"task": "bricks-clutter", "faults": "hard", "episode_budget": BRICKS_CLUTTER_BUDGET}, CLUTTER_SOLVED),
    Target("microwave-noisy", "microwave, noisy",
           {"task": "microwave", "faults": "noisy", "episode_budget": BRICKS_CLUTTER_BUDGET}, MICROWAVE_SOLVED),
    Target("courier-noisy", "courier, noisy",
           {"task": "courier", "faults": "noisy", "episode_budget": BRICKS_CLUTTER_BUDGET}, COURIER_SOLVED),
)
"""Where the planner applies: the paper's scenarios 1 and 3, the brick tower (a task of
the tutorial's size), the cluttered bricks, the microwave, whose starts are often not
the tidy one, and the courier, whose plan's way fails where the world put the parcel on
the floor."""
TRANSFER_TARGETS: tuple[Target, ...] = tuple(
    target for target in TARGETS
    if target.name in ("s1-deterministic", "s1-stoch3", "s2-stoch3", "s3-deterministic", "s3-stoch3")
)
"""The paper's conditions MuJoCo models (its safety level is left out: the safe moves would drive the normal path)."""
TRANSFER = Comparison(
    TRANSFER_TARGETS,
    (Method("default", "default", {"preset": "default"}),
     Method("confirmed", "default, confirmed in MuJoCo", {"preset": "default", "confirm_in": "mujoco"})),
    detailed="mujoco",
)
PLANNING = Comparison(
    PLANNING_TARGETS,
    (Method("racing", "GP alone", {"preset": "racing"}),
     Method("default", "planner + GP (the default search)", {"preset": "default"})),
    plans=True,
    plans_from="default",
)
CHORES_TARGETS: tuple[Target, ...] = (
    Target("dishes-noisy", "dishes, noisy", {"task": "dishes", "faults": "noisy"}, DISHES_SOLVED),
    Target("restock-noisy", "restock, noisy", {"task": "restock", "faults": "noisy"}, RESTOCK_SOLVED),
    Target("assembly-noisy", "assembly (six steps), noisy", {"task": "assembly", "faults": "noisy"},
           AssemblyTask(6).solved_tree),
)
"""Chains of actions per item with no planning model and a fitness paid at the end."""
CHORES = Comparison(
    CHORES_TARGETS,
    (Method("default-0.9.0", "the default of evobt 0.9.0 (no stepping stones)", {"preset": "default",
                                                                                "stepping_stones": 0}),
     Method("default", "default", {"preset": "default"})),
    tidiness=20_000,
)
CHAIN_STEPS = tuple(range(3, 10))
CHAINS = Comparison(
    tuple(Target(f"assembly-{steps}", f"assembly, {steps} steps, noisy", {"task": f"assembly-{steps}",
                 "faults": "noisy"}, AssemblyTask(steps).solved_tree) for steps in CHAIN_STEPS),
    (Method("default", "default", {"preset": "default"}),),
)
"""The limit: the assembly chain from three steps to nine, the default on each."""


def run_seed(experiment_seed: int, condition: str, index: int) -> int:
    digest = hashlib.sha256(f"{experiment_seed}/{condition}/{index}".encode()).digest()
    return int.from_bytes(digest[:8], "big") & MAX_SEED


def _extra_behaviours(pool_name: str) -> int:
    return len(pool(pool_name).leaves) - len(pool("scenario1").leaves)


def _noise_conditions() -> tuple[Condition, ...]:
    conditions = []
    for name, pool_name in (("necessary", "scenario1"), ("low-noise", "scenario1-low-noise"),
                            ("high-noise", "scenario1-high-noise")):
        extra = _extra_behaviours(pool_name)
        label = "necessary behaviors" if extra == 0 else f"+{extra} non-essential behaviors"
        conditions.append(Condition(name, label, {"faults": "stoch3", "pool": pool_name}))
    return tuple(conditions)


EXPERIMENTS: dict[str, Experiment] = {
    "faults": Experiment(
        "faults",
        "Impact of the failure probabilities (scenario 1)",
        tuple(
            Condition(level, level, {"faults": level})
            for level in ("deterministic", "stoch1", "stoch2", "stoch3", "stoch4")
        ),
        threshold=-100.0,
    ),
    "noise": Experiment("noise", "Effect of non-essential behaviors (scenario 1, stoch3)", _noise_conditions(), -100.0),
    "safety": Experiment(
        "safety",
        "Impact of the failure cost on the fitness (scenario 1, safety level)",
        (
            Condition("delta0", "delta 0 (risky path)", {"faults": "safety", "delta": 0.0}),
            Condition("delta150", "delta 150 (safe path)", {"faults": "safety", "delta": 150.0}),
        ),
        threshold=-200.0,
    ),
    "scenarios": Experiment(
        "scenarios",
        "Learning tasks of increasing difficulty (stoch3)",
        tuple(Condition(f"scenario{k}", f"scenario {k}", {"scenario": k, "faults": "stoch3"}) for k in (1, 2, 3)),
        threshold=-100.0,
    ),
    "search": Experiment(
        "search",
        "The paper's GP and the racing search against an expert's trees",
        SEARCHES.conditions(),
        threshold=None,
        comparison=SEARCHES,
    ),
    "transfer": Experiment(
        "transfer",
        "Learned trees in MuJoCo: the default search, without and with confirmation in MuJoCo",
        TRANSFER.conditions(),
        threshold=None,
        comparison=TRANSFER,
    ),
    "planning": Experiment(
        "planning",
        "Planning and learning: the planner alone, GP alone, and GP starting from the planner's tree",
        PLANNING.conditions(),
        threshold=None,
        comparison=PLANNING,
    ),
    "chores": Experiment(
        "chores",
        "Learning where nothing shows the way: chains per item, no planning model, a fitness paid at the end",
        CHORES.conditions(),
        threshold=None,
        comparison=CHORES,
    ),
    "chains": Experiment(
        "chains",
        "How long a chain the default learns: the assembly task from three steps to nine",
        CHAINS.conditions(),
        threshold=None,
        comparison=CHAINS,
    ),
}


def experiment(name: str) -> Experiment:
    try:
        return EXPERIMENTS[name]
    except KeyError:
        raise EvobtError(f"unknown experiment {name!r}; known: {', '.join(EXPERIMENTS)}") from None


def task_faults_experiment(spec: str, task: Task) -> Experiment:
    """The ``faults`` experiment of any task: every one of its fault levels, side by side.

    The threshold is the task's optional ``fitness_threshold`` attribute."""
    threshold = getattr(task, "fitness_threshold", None)
    if threshold is not None and not isinstance(threshold, (int, float)):
        raise EvobtError(f"fitness_threshold of task {task.name} must be a number, not {threshold!r}")
    return Experiment(
        "faults",
        f"Impact of the fault levels (task {task.name})",
        tuple(Condition(level, level, {"task": spec, "faults": level}) for level in task.fault_levels),
        threshold=None if threshold is None else float(threshold),
        task=spec,
    )
