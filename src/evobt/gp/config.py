"""The configuration of a learning run: task, GP parameters, budget, seed.

Defaults are the paper's Table I; presets (:mod:`evobt.gp.presets`) start from other
values. A configuration is plain data: it is written to ``config.toml`` in the run
folder, with the evobt ``version`` that wrote it, and can be read back with ``--config``.
A configuration that names its ``version`` is complete: keys it does not hold take the
values of :class:`LearnConfig`, which are what evobt did before those keys existed, and
its preset is not applied again. So a run folder repeats its run whatever a later
version's presets say; a configuration without ``version`` (written by hand, or by
evobt 0.1.0, whose presets never change) starts from its preset.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.gp.initial import initial_tree_texts, planned_tree
from evobt.gp.presets import DEFAULT_PRESET, OFFERED_PRESETS, PRESETS
from evobt.rng import MAX_SEED
from evobt.tasks.base import Task, noise_free
from evobt.tasks.pickplace.task import PickPlaceTask
from evobt.tasks.registry import load_task, scenario_options
from evobt.version import __version__

SEARCH_NAMES = ("racing", "paper-gp")
EXECUTORS = ("local", "ray")



@dataclass(frozen=True)
class LearnConfig:
    """Everything that decides a learning run's result (wall time aside)."""

    task: str = "pickplace"
    scenario: int = 1
    faults: str = ""
    pool: str = ""
    delta: float = 0.0
    seed: int = 0
    generations: int = 8000
    episode_budget: int = 0
    population: int = 30
    initial_length: int = 4
    crossover_fraction: float = 0.4
    mutation_fraction: float = 0.6
    crossover_rounds: int = 2
    mutation_offspring: int = 2
    p_change: float = 0.3
    p_add: float = 0.4
    p_delete: float = 0.3
    control_probability: float = 0.5
    condition_probability: float = 0.3
    elite_fraction: float = 0.1
    reevaluate: bool = True
    fresh_offspring: bool = True
    final_episodes: int = 1000
    target_fitness: float = math.inf
    preset: str = "paper"
    search: str = "paper-gp"
    # the racing search (evobt.gp.racing.search); the paper's GP ignores these
    islands: int = 4
    grafts: int = 6
    race_start: int = 10
    race_step: int = 10
    race_max: int = 400
    restart_after: int = 400
    migrate_every: int = 50
    select_candidates: int = 16
    select_episodes: int = 2000
    confirm_episodes: int = 2000
    simplify: bool = True
    # the final local search (evobt.gp.racing.polish): at most polish_edits edits (0: none), each
    # neighbour screened on polish_screen episodes, the polish_shortlist best checked on
    # polish_check episodes; it spends at most polish_share of the episodes the evolution spent
    polish_edits: int = 0
    polish_share: float = 0.4
    polish_screen: int = 500
    polish_check: int = 20000
    polish_shortlist: int = 5
    # when no single edit passes, polishing tries a guarded action (a condition and an action
    # in a new branch) at every place, in one more round (evobt.gp.racing.polish)
    polish_branches: bool = False
    # under faults, every neighbour is first screened on polish_quick_screen episodes and only
    # the best quarter on polish_screen (0, or not below polish_screen: all on polish_screen)
    polish_quick_screen: int = 0
    # trees that join generation 0 (text forms, distinct); random trees fill the rest
    initial_trees: tuple[str, ...] = ()
    # with no initial trees given: start from the planner's tree when the task declares
    # preconditions and effects (the tree is then recorded in initial_trees)
    start_from_plan: bool = False
    # the plan (start_from_plan, --init plan) tries in turn the uncertain actions that make a
    # condition true (scenario 2: each table); false, the first of them only
    plan_alternatives: bool = False
    # the final candidates are also played in the task confirm_in (a detailed simulator such
    # as "mujoco"; empty: none), at most confirm_in_episodes episodes each at each level
    # checked (a sequential test: fewer once the 95 % interval decides); the reported tree is
    # the best that holds there (success no lower by more than confirm_in_slack; by no more
    # than half of it, if any candidate or repair does)
    confirm_in: str = ""
    confirm_in_episodes: int = 60
    confirm_in_slack: float = 0.1
    confirm_in_candidates: int = 10
    # when no candidate holds, a local search repairs the best one, within this many detailed episodes
    confirm_in_repair_episodes: int = 320
    # the reported tree is tidied (evobt.gp.racing.tidy): every edit that only takes away is
    # judged on tidy_episodes common episodes (0: no tidying)
    tidy_episodes: int = 0
    # the racing search stops evolving once its best settled tree (a whole race run) has not
    # improved beyond its interval for stop_patience times the episodes spent when it last did
    # (0: never), and for at least stop_min_generations generations
    stop_patience: float = 0.0
    stop_min_generations: int = 0
    # stop evolving once the run has taken this many seconds of wall time (0: no limit); the
    # final choice still runs. A run with a time limit depends on the machine's speed.
    time_limit_s: float = 0.0
    # how the run is carried out, never what it gives (left out when comparing runs):
    # workers that score its batches (0: one per core, 1: the run's own process only),
    # "local" processes or "ray" tasks, and the Ray cluster to join (empty: a private instance)
    workers: int = 0
    executor: str = "local"
    ray_address: str = ""
    # the plan (start_from_plan, --init plan) is repaired on sampled episodes of the run's
    # fault level, drawn from its seed (evobt.plan.repair); false, the tidy plan
    plan_repair: bool = False
    # with no initial trees and no planning model, when random trees complete no episode:
    # a search for stepping stones (evobt.gp.stepping_stones) of at most this many episodes
    # gives generation 0 its trees (recorded in initial_trees); 0: none
    stepping_stones: int = 0
    # searches for stepping stones side by side, each with an archive of its own (the
    # second buckets what a tree did more finely), sharing that budget
    stepping_stones_archives: int = 1
    # the racing search reads a tree's mean through a reference tree on the same episodes
    # (evobt.gp.racing.pairing); set for runs that start from stepping stones
    race_paired: bool = False
    # the evobt version that wrote this configuration (empty: this version)
    version: str = ""

    def __post_init__(self) -> None:
        if not self.version:
            object.__setattr__(self, "version", __version__)
        if not isinstance(self.task, str) or not self.task:
            raise EvobtError("task must be a name such as 'pickplace' or 'package.module:NAME'")
        task = self.load_task()
        if not self.faults:
            object.__setattr__(self, "faults", task.default_faults)
        if not self.pool and isinstance(self.faults, str):
            pool = task.pool_for(self.faults) if hasattr(task, "pool_for") else task.default_pool
            object.__setattr__(self, "pool", pool)
        _check(self, task)
        if self.start_from_plan and not self.initial_trees and getattr(task, "planning_model", None) is not None:
            planned = planned_tree(task, self.faults, self.pool, self.plan_alternatives, self.plan_repair, self.seed)
            object.__setattr__(self, "initial_trees", (tree_to_text(planned),))
        object.__setattr__(
            self, "initial_trees", initial_tree_texts(self.initial_trees, task, self.pool, self.population)
        )

    def load_task(self) -> Task:
        """The task object this configuration learns for."""
        _check_scenario(self.scenario, self.delta)
        if self.task == "pickplace":
            return PickPlaceTask(self.scenario, float(self.delta))
        return _load(self.task, **scenario_options(self.scenario, self.delta))

    @property
    def reevaluates(self) -> bool:
        """Re-evaluation applies only where actions can fail (the paper's stochastic runs)."""
        return self.reevaluate and not noise_free(self.load_task(), self.faults)

    @property
    def crossover_parents(self) -> int:
        """An even number of crossover parents (pairs)."""
        return int(round(self.crossover_fraction * self.population)) // 2 * 2

    @property
    def mutation_parents(self) -> int:
        return int(round(self.mutation_fraction * self.population))

    @property
    def n_elites(self) -> int:
        return int(round(self.elite_fraction * self.population))

    @property
    def initial_genomes(self) -> list[Tree]:
        """The initial trees as token tuples, in order."""
        return [tuple(text.split()) for text in self.initial_trees]

    def to_dict(self) -> dict[str, Any]:
        """Plain values, as ``config.toml`` and checkpoints hold them. ``initial_trees`` is
        left out when empty, so that a run without initial trees writes the configuration
        that folders written before the field existed hold (and those folders resume); so
        are ``start_from_plan``, ``plan_alternatives`` and ``plan_repair`` when false, the polishing fields
        when polishing is off, and ``polish_branches`` and ``polish_quick_screen`` when
        false or 0. ``version`` says which evobt wrote them (see :func:`make_config`)."""
        values = asdict(self)
        trees = values.pop("initial_trees")
        if trees:
            values["initial_trees"] = list(trees)
        for name in ("start_from_plan", "plan_alternatives", "plan_repair", "race_paired"):
            if not values[name]:
                del values[name]
        if not values["polish_edits"]:
            for name in POLISH_FIELDS:
                del values[name]
        for name in ("polish_branches", "polish_quick_screen", "time_limit_s", "stop_patience", "stop_min_generations",
                     "tidy_episodes", "stepping_stones"):
            if name in values and not values[name]:
                del values[name]
        if "stepping_stones" not in values or values["stepping_stones_archives"] == 1:
            del values["stepping_stones_archives"]
        if not values["confirm_in"]:
            for name in CONFIRM_IN_FIELDS:
                del values[name]
        return values


CONFIRM_IN_FIELDS = (
    "confirm_in", "confirm_in_episodes", "confirm_in_slack", "confirm_in_candidates", "confirm_in_repair_episodes",
)
POLISH_FIELDS = (
    "polish_edits", "polish_share", "polish_screen", "polish_check", "polish_shortlist", "polish_branches",
    "polish_quick_screen",
)
_INT_FIELDS = {f.name for f in fields(LearnConfig) if f.type in ("int", int)}
_FLOAT_FIELDS = {f.name for f in fields(LearnConfig) if f.type in ("float", float)}
_PROBABILITIES = (
    "crossover_fraction",
    "mutation_fraction",
    "p_change",
    "p_add",
    "p_delete",
    "control_probability",
    "condition_probability",
    "elite_fraction",
)


def _check_scenario(scenario: object, delta: object) -> None:
    """The scenario and delta of any task, checked before a task is made of them (a task
    made by name is cached by its options, which must therefore be plain values)."""
    if isinstance(scenario, bool) or scenario not in (1, 2, 3):
        raise EvobtError(f"scenario must be 1, 2 or 3, not {scenario!r}")
    if isinstance(delta, bool) or not isinstance(delta, (int, float)) or not math.isfinite(delta) or delta < 0:
        raise EvobtError(f"delta must be a finite number >= 0, not {delta!r}")


@functools.cache
def _load(spec: str, **options: Any) -> Task:
    return load_task(spec, **options)


def _check(config: LearnConfig, task: Task) -> None:
    for name in _INT_FIELDS:
        value = getattr(config, name)
        if isinstance(value, bool) or not isinstance(value, int):
            raise EvobtError(f"{name} must be a whole number, not {value!r}")
    for name in _FLOAT_FIELDS:
        value = getattr(config, name)
        finite_only = name != "target_fitness"
        if (
            isinstance(value, bool)
            or not isinstance(value, (int, float))
            or math.isnan(value)
            or (finite_only and not math.isfinite(value))
        ):
            raise EvobtError(f"{name} must be a finite number, not {value!r}")
        object.__setattr__(config, name, float(value))
    flags = ("reevaluate", "fresh_offspring", "simplify", "start_from_plan", "plan_alternatives", "plan_repair",
             "polish_branches")
    for name in flags:
        if not isinstance(getattr(config, name), bool):
            raise EvobtError(f"{name} must be true or false")
    for name in ("faults", "pool", "preset", "search", "version", "executor", "ray_address"):
        if not isinstance(getattr(config, name), str):
            raise EvobtError(f"{name} must be a string")
    if config.faults not in task.fault_levels:
        known = ", ".join(task.fault_levels)
        raise EvobtError(f"unknown fault level {config.faults!r} of task {task.name}; known levels: {known}")
    if config.pool not in task.pools:
        raise EvobtError(f"unknown pool {config.pool!r} of task {task.name}; known pools: {', '.join(task.pools)}")
    if config.preset not in PRESETS:
        raise EvobtError(f"unknown preset {config.preset!r}; known presets: {', '.join(OFFERED_PRESETS)}")
    if config.search not in SEARCH_NAMES:
        raise EvobtError(f"unknown search {config.search!r}; known searches: {', '.join(SEARCH_NAMES)}")
    _check_racing(config)
    _check_execution(config)
    if config.delta < 0:
        raise EvobtError(f"delta must not be negative, not {config.delta}")
    if not 0 <= config.seed <= MAX_SEED:
        raise EvobtError(f"seed must be from 0 to 2**63-1, not {config.seed}")
    if config.population < 4:
        raise EvobtError(f"population must be at least 4, not {config.population}")
    if config.population > 100_000:
        raise EvobtError(f"population must be at most 100000, not {config.population}")
    if config.generations < 1:
        raise EvobtError(f"generations must be at least 1, not {config.generations}")
    if config.episode_budget < 0:
        raise EvobtError("episode_budget must be 0 (no budget) or positive")
    if not 1 <= config.initial_length <= 1000:
        raise EvobtError(f"initial_length must be from 1 to 1000, not {config.initial_length}")
    if not 1 <= config.crossover_rounds <= 100 or not 1 <= config.mutation_offspring <= 100:
        raise EvobtError("crossover_rounds and mutation_offspring must be from 1 to 100")
    if not 1 <= config.final_episodes <= 10_000_000:
        raise EvobtError("final_episodes must be from 1 to 10000000")
    for name in _PROBABILITIES:
        value = getattr(config, name)
        if not 0.0 <= value <= 1.0:
            raise EvobtError(f"{name}={value} is outside [0, 1]")
    total = config.crossover_fraction + config.mutation_fraction
    if total > 1.0 + 1e-9 or total <= 0.0:
        raise EvobtError(f"crossover_fraction + mutation_fraction = {total:g}; it must be in (0, 1]")
    weights = config.p_change + config.p_add + config.p_delete
    if abs(weights - 1.0) > 1e-9:
        raise EvobtError(f"p_change + p_add + p_delete = {weights:g}; it must be 1")
    if config.crossover_parents < 2 and config.mutation_parents < 1:
        raise EvobtError("the population is too small for any crossover or mutation parent")


def _check_racing(config: LearnConfig) -> None:
    if not 1 <= config.islands <= 1000:
        raise EvobtError(f"islands must be from 1 to 1000, not {config.islands}")
    if not 1 <= config.race_start <= config.race_max <= 1_000_000:
        raise EvobtError("race_start and race_max must satisfy 1 <= race_start <= race_max <= 1000000")
    if not 0 <= config.race_step <= config.race_max:
        raise EvobtError(f"race_step must be from 0 to race_max, not {config.race_step}")
    for name in ("restart_after", "migrate_every", "grafts"):
        if getattr(config, name) < 0:
            raise EvobtError(f"{name} must be 0 (never) or positive, not {getattr(config, name)}")
    if not 1 <= config.select_candidates <= 10_000:
        raise EvobtError(f"select_candidates must be from 1 to 10000, not {config.select_candidates}")
    if not 0 <= config.polish_edits <= 10_000:
        raise EvobtError(f"polish_edits must be from 0 (no polishing) to 10000, not {config.polish_edits}")
    if not 1 <= config.polish_shortlist <= 10_000:
        raise EvobtError(f"polish_shortlist must be from 1 to 10000, not {config.polish_shortlist}")
    if not 0 < config.polish_share <= 100:
        raise EvobtError(f"polish_share must be above 0 and at most 100, not {config.polish_share}")
    if not 0 <= config.polish_quick_screen <= 10_000_000:
        raise EvobtError(f"polish_quick_screen must be from 0 (none) to 10000000, not {config.polish_quick_screen}")
    if not 0 <= config.stop_patience <= 1000:
        raise EvobtError(f"stop_patience must be from 0 (never stop early) to 1000, not {config.stop_patience}")
    if not isinstance(config.confirm_in, str):
        raise EvobtError("confirm_in must be the name of a task, such as 'mujoco'")
    if not 1 <= config.confirm_in_episodes <= 100_000:
        raise EvobtError(f"confirm_in_episodes must be from 1 to 100000, not {config.confirm_in_episodes}")
    if not 0 <= config.confirm_in_slack <= 1:
        raise EvobtError(f"confirm_in_slack={config.confirm_in_slack} is outside [0, 1]")
    if not 1 <= config.confirm_in_candidates <= 1000:
        raise EvobtError(f"confirm_in_candidates must be from 1 to 1000, not {config.confirm_in_candidates}")
    if not 0 <= config.confirm_in_repair_episodes <= 10_000_000:
        raise EvobtError(
            f"confirm_in_repair_episodes must be from 0 to 10000000, not {config.confirm_in_repair_episodes}"
        )
    if not 0 <= config.tidy_episodes <= 10_000_000:
        raise EvobtError(f"tidy_episodes must be from 0 (no tidying) to 10000000, not {config.tidy_episodes}")
    if not 0 <= config.stepping_stones <= 100_000_000:
        raise EvobtError(f"stepping_stones must be from 0 (none) to 100000000 episodes, not {config.stepping_stones}")
    if not 1 <= config.stepping_stones_archives <= 16:
        raise EvobtError(f"stepping_stones_archives must be from 1 to 16, not {config.stepping_stones_archives}")
    if config.stop_min_generations < 0:
        raise EvobtError(f"stop_min_generations must be 0 or positive, not {config.stop_min_generations}")
    for name in ("select_episodes", "confirm_episodes", "polish_screen", "polish_check"):
        if not 1 <= getattr(config, name) <= 10_000_000:
            raise EvobtError(f"{name} must be from 1 to 10000000, not {getattr(config, name)}")


def _check_execution(config: LearnConfig) -> None:
    if not 0 <= config.workers <= 4096:
        raise EvobtError(f"workers must be from 0 (one per core) to 4096, not {config.workers}")
    if config.executor not in EXECUTORS:
        raise EvobtError(f"unknown executor {config.executor!r}; known: {', '.join(EXECUTORS)}")
    if config.ray_address and config.executor != "ray":
        raise EvobtError("ray_address is for the ray executor (executor = \"ray\")")
    if config.time_limit_s < 0:
        raise EvobtError(f"time_limit_s must be 0 (no limit) or positive, not {config.time_limit_s}")


def _suggest(key: str) -> str:
    import difflib  # only for this message: a valid configuration never needs it

    near = difflib.get_close_matches(key, [f.name for f in fields(LearnConfig)], n=1)
    return f"; did you mean {near[0]!r}?" if near else ""


def make_config(values: dict[str, Any]) -> LearnConfig:
    """A configuration from plain values: the preset first, then the values over it; or,
    when ``values`` names its ``version`` (a run's ``config.toml``), the values alone."""
    known = {f.name for f in fields(LearnConfig)}
    for key in values:
        if key not in known:
            raise EvobtError(f"unknown configuration key {key!r}{_suggest(key)}")
    preset = values.get("preset", DEFAULT_PRESET)
    if not isinstance(preset, str) or preset not in PRESETS:
        raise EvobtError(f"unknown preset {preset!r}; known presets: {', '.join(OFFERED_PRESETS)}")
    if "version" in values:
        return LearnConfig(**{**values, "preset": preset})
    merged = {**PRESETS[preset], **values, "preset": preset}
    return LearnConfig(**merged)


def same_run(recorded: dict[str, Any], config: LearnConfig) -> bool:
    """Whether a configuration recorded as plain values (a checkpoint's) is ``config``: the
    keys either lacks at their base values, whatever version wrote it."""
    return _normalized(recorded) == _normalized(config.to_dict())


EXECUTION_FIELDS = ("workers", "executor", "ray_address")
"""Fields that say how a run is carried out, not what it gives: a run may resume with others."""


def _normalized(values: dict[str, Any]) -> dict[str, Any]:
    merged = {**{f.name: f.default for f in fields(LearnConfig)}, "initial_trees": [], **values}
    for name in ("version", *EXECUTION_FIELDS):
        merged.pop(name)
    return merged


def load_config_file(path: Path) -> dict[str, Any]:
    """The values of a TOML configuration file (a flat table, as ``config.toml`` is)."""
    try:
        with path.open("rb") as handle:
            data = tomllib.load(handle)
    except OSError as exc:
        raise EvobtError(f"cannot read {path}: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise EvobtError(f"{path}: not valid TOML: {exc}") from None
    for key, value in data.items():
        if isinstance(value, dict):
            raise EvobtError(f"{path}: unexpected table [{key}]; the configuration is one flat table")
    return data


def with_overrides(config: LearnConfig, **changes: Any) -> LearnConfig:
    return replace(config, **changes)
