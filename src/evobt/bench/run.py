"""What ``evobt bench`` measures, in which sizes, and the collected results."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from evobt.bench import measure
from evobt.bench.fitted import fitted_section
from evobt.bench.mujoco import mujoco_installed, mujoco_timing, robosuite_installed
from evobt.bench.python_engine import EngineRow, measure_python_engine
from evobt.bench.sections import Section
from evobt.bench.stones import stones_section
from evobt.bench.trees import STANDARD_COUNT, STANDARD_SEED, standard_trees
from evobt.bench.workers import worker_section
from evobt.tasks.pickplace.settings import PickPlaceSettings

ENGINES = ("fast", "reference", "pytrees")
LEVELS = ("deterministic", "stoch3")


@dataclass(frozen=True)
class Plan:
    """Sizes of one benchmark: how many trees, episodes per tree per engine, generations."""

    trees: int = STANDARD_COUNT
    episodes: dict[str, int] = field(default_factory=lambda: {"fast": 200, "reference": 2, "pytrees": 1})
    process_episodes: int = 1000
    process_repeats: int = 5
    generations: int = 8000
    learn_process: bool = True
    default_search: bool = True
    worker_budget: int = 60_000
    """Episodes of each whole run of a Python task on 1 and 2 workers and on Ray (0: none)."""
    python_engine_episodes: int = 2000
    repeats: int = measure.REPEATS
    mujoco_episodes: int = 10
    mujoco_repeats: int = 3
    robosuite_episodes: int = 2
    """A robosuite episode of Fig. 1 is about a minute: two, once."""
    fitted_episodes: int = 20
    """Episodes per standard tree of a fitted model, on each path."""
    stones_episodes: int = 20
    """Episodes per tree of the stepping stones' watched episodes, on each path."""

    @classmethod
    def quick(cls, trees: int = 200, generations: int = 300) -> Plan:
        return cls(
            trees=trees,
            episodes={"fast": 50, "reference": 1, "pytrees": 1},
            process_episodes=500,
            process_repeats=3,
            generations=generations,
            learn_process=False,
            default_search=False,
            worker_budget=0,
            mujoco_episodes=1,
            mujoco_repeats=1,
            robosuite_episodes=0,
            python_engine_episodes=400,
            fitted_episodes=2,
            stones_episodes=2,
        )


@dataclass
class Results:
    plan: Plan
    engines: dict[tuple[str, str], measure.Timing] = field(default_factory=dict)
    missing: list[str] = field(default_factory=list)
    batch: dict[str, measure.Timing] = field(default_factory=dict)
    process: dict[str, measure.Timing] = field(default_factory=dict)
    startup_s: float = 0.0
    learning: list[measure.LearningTiming] = field(default_factory=list)
    learn_process_s: dict[str, float] = field(default_factory=dict)
    default_search_s: dict[str, float] = field(default_factory=dict)
    mujoco: dict[str, measure.Timing] = field(default_factory=dict)
    robosuite: dict[str, measure.Timing] = field(default_factory=dict)
    python_engine: list[EngineRow] = field(default_factory=list)
    sections: list[Section] = field(default_factory=list)
    """Tables of their own, after the main one."""
    tree_count: int = 0
    process_engine: str = "fast"
    process_episodes: int = 0

    def __post_init__(self) -> None:
        if not self.process_episodes:
            self.process_episodes = self.plan.process_episodes


def run_benchmark(plan: Plan, progress: Callable[[str], None] = lambda _: None) -> Results:
    trees = standard_trees(plan.trees, STANDARD_SEED)
    results = Results(plan, tree_count=len(trees))
    for name in ENGINES:
        evaluator = measure.load_engine(name)
        if evaluator is None:
            results.missing.append(name)
            continue
        for level in LEVELS:
            progress(f"{name} {level}")
            settings = PickPlaceSettings.of(1, level)
            results.engines[(name, level)] = measure.engine_timing(
                evaluator, trees, settings, plan.episodes[name], plan.repeats
            )
            if name == "fast":
                results.batch[level] = measure.batch_timing(trees, settings, plan.episodes[name], plan.repeats)
    if ("fast", LEVELS[0]) not in results.engines:
        results.process_engine = "reference"
        results.process_episodes = plan.episodes["reference"]
    progress("evobt evaluate processes")
    results.startup_s = measure.startup_seconds(plan.process_repeats)
    for level in LEVELS:
        results.process[level] = measure.process_timing(
            trees, level, results.process_episodes, results.process_engine, plan.process_repeats
        )
    for level in LEVELS:
        progress(f"learning {level}")
        timing = measure.learning_timing(level, plan.generations, "auto")
        results.learning.append(timing)
        if plan.learn_process and not timing.skipped:
            results.learn_process_s[level] = measure.learn_process_seconds(level, plan.generations, "auto")
    if mujoco_installed():
        for level in LEVELS:
            progress(f"mujoco {level}")
            results.mujoco[level] = mujoco_timing(level, plan.mujoco_episodes, plan.mujoco_repeats)
    if plan.robosuite_episodes and robosuite_installed():
        for level in LEVELS:
            progress(f"robosuite {level}")
            results.robosuite[level] = mujoco_timing(level, plan.robosuite_episodes, 1, "robosuite")
    if plan.default_search:
        for level in LEVELS:
            progress(f"default search {level}")
            results.default_search_s[level] = measure.default_search_seconds(level, "auto")
    results.python_engine = measure_python_engine(plan.python_engine_episodes, plan.repeats, progress)
    if plan.fitted_episodes:
        progress("a fitted model's episodes")
        results.sections.append(fitted_section(trees, plan.fitted_episodes, plan.repeats))
    if plan.stones_episodes:
        progress("stepping stones' watched episodes")
        results.sections.append(stones_section(plan.stones_episodes, plan.repeats))
    if plan.worker_budget:
        progress("whole runs of Python tasks on 1 and 2 workers and on Ray")
        results.sections.append(worker_section(plan.worker_budget))
    return results
