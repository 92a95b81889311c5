"""``evobt learn --task mujoco --via-model``: from nothing to a tree that holds in the detailed task.

Round 0 plays exploratory trees in the detailed task (:mod:`.explore`). Each round then

1. fits a model to every detailed episode so far (``round-N/model.json``);
2. learns in it with evobt's default search (``round-N/run``, a run folder like any),
   starting from the planner's tree where there is one and every earlier round's tree;
3. plays the learned tree on fresh detailed episodes, which join the data, and where it
   does not hold, probes of it (:func:`.explore.probe`) too;
4. stops when the tree holds: its detailed success reaches the target and is no lower
   than the model's estimate (1000 fresh model episodes) by more than the slack; or when
   the budget of detailed episodes is spent, reporting the tree that did best in detail.

Every episode is appended to ``episodes.jsonl`` as it is recorded and every round to
``rounds.tsv`` and ``via_model.json``, so ``evobt learn --resume DIR`` continues from
the last round finished (an unfinished round's learning run resumes where it stopped).
"""

from __future__ import annotations

import json
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from evobt.errors import EvobtError
from evobt.evaluate.workers import available_cores
from evobt.fitting.explore import guiding_trees, probe, schedule
from evobt.fitting.fit import fit_seed, source_of
from evobt.fitting.play import DetailedTask, record_episodes
from evobt.genome.forms import tree_to_text
from evobt.genome.tokens import Tree
from evobt.gp.config import make_config
from evobt.learn import learn, resume
from evobt.learn.detailed_play import within
from evobt.learn.lock import LOCK_NAME, folder_lock
from evobt.rng import RandomStream
from evobt.stats import wilson_interval
from evobt.tasks.fitted.model import fit_model, load_model, save_model
from evobt.tasks.fitted.record import EpisodeLog
from evobt.tasks.fitted.task import FittedTask
from evobt.tasks.registry import scenario_options

ROUND_EPISODE_BUDGET = 1_000_000
"""Model episodes each round's learning run may use, unless told otherwise: a model's
episodes are ticked by Python behaviors, so a run left to settle takes minutes, and a
run started from the planner's tree has found its tree long before."""
STATE_FILE = "via_model.json"
EPISODES_FILE = "episodes.jsonl"
ROUNDS_FILE = "rounds.tsv"
ROUNDS_HEADER = ("round\tdetailed_episodes\tstates\tpairs\tmodel_success\tfallback_share\tdetailed_success\tholds"
                 "\twall_s\ttree\n")
PROBE_SALT = 0x960BE
FALLBACK_EPISODES = 200
"""Model episodes of each round's tree that measure how much of its play ran on fallbacks."""


@dataclass(frozen=True)
class ViaModelConfig:
    task: str
    options: dict[str, Any]
    faults: str
    seed: int
    workers: int = 1
    first_episodes: int = 200
    """Exploratory detailed episodes before the first fit."""
    confirm_episodes: int = 20
    """Detailed episodes of each round's learned tree."""
    probe_episodes: int = 20
    """Detailed episodes of probes of a round's learned tree when it does not hold."""
    budget: int = 1000
    """Most detailed episodes of the whole loop."""
    slack: float = 0.05
    target: float = 1.0
    """The detailed success a tree must also reach to hold: a model that knows too little
    of the recoveries agrees with a tree that fails often, and more rounds teach it more."""
    learn_values: dict[str, Any] = field(default_factory=dict)
    """Further configuration of each round's learning run (a time limit, a preset)."""

    def check(self) -> None:
        if self.first_episodes + self.confirm_episodes > self.budget:
            raise EvobtError(f"a budget of {self.budget} detailed episodes leaves no room for "
                             f"{self.first_episodes} exploratory and {self.confirm_episodes} confirming ones")


@dataclass
class Round:
    number: int
    detailed_episodes: int
    """Detailed episodes the round's model was fitted to."""
    states: int
    pairs: int
    tree: str
    model_success: float
    detailed_success: float
    detailed_ci95: tuple[float, float]
    holds: bool
    wall_s: float
    fallback_share: float = 0.0
    """The share of the learned tree's steps in the model that ran on fallbacks (its fresh model episodes)."""


@dataclass
class ViaModelResult:
    folder: Path
    tree: str
    detailed_success: float
    holds: bool
    rounds: list[Round]
    detailed_episodes: int
    wall_s: float


class EpisodeFile:
    """The loop's detailed episodes, one JSON line each, appended as they come."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def read(self) -> list[EpisodeLog]:
        if not self.path.exists():
            return []
        logs = []
        good = 0
        data = self.path.read_bytes()
        for line in data.splitlines(keepends=True):
            if not line.endswith(b"\n"):
                break  # cut short by a kill: dropped, and played again
            try:
                logs.append(EpisodeLog.from_data(json.loads(line)))
            except (ValueError, KeyError, TypeError, IndexError) as exc:
                raise EvobtError(f"{self.path}: episode {len(logs) + 1} is corrupt ({type(exc).__name__})") from None
            good += len(line)
        if good != len(data):
            with self.path.open("r+b") as handle:
                handle.truncate(good)
        return logs

    def append(self, logs: list[EpisodeLog]) -> None:
        with self.path.open("a", encoding="utf-8") as handle:
            for log in logs:
                handle.write(json.dumps(log.as_data()) + "\n")
            handle.flush()
            os.fsync(handle.fileno())


def via_model_config(given: dict[str, Any], workers: int | None, budget: int | None,
                     target: float | None = None) -> ViaModelConfig:
    """The loop's configuration from ``evobt learn``'s options: the task's, the seed, and
    the rest for each round's learning run."""
    values = dict(given)
    task = str(values.pop("task", "pickplace"))
    options = scenario_options(values.pop("scenario", None), values.pop("delta", None))
    detailed = DetailedTask(task, options).load()
    faults = str(values.pop("faults", None) or detailed.default_faults)
    if faults not in detailed.fault_levels:
        raise EvobtError(f"unknown fault level {faults!r}; task {task!r} has {', '.join(detailed.fault_levels)}")
    seed = int(values.pop("seed", 0))
    values.setdefault("episode_budget", ROUND_EPISODE_BUDGET)
    return ViaModelConfig(task, options, faults, seed, workers or available_cores(),
                          budget=budget or ViaModelConfig.budget,
                          target=ViaModelConfig.target if target is None else target, learn_values=values)


def via_model_config_of(folder: Path) -> ViaModelConfig:
    """The configuration a --via-model folder was started with."""
    recorded = _read_state(Path(folder) / STATE_FILE)
    try:
        return ViaModelConfig(**recorded["config"])
    except (KeyError, TypeError) as exc:
        raise EvobtError(f"{folder / STATE_FILE} holds no --via-model configuration ({exc})") from None


def via_model(config: ViaModelConfig, out: Path, *, quiet: bool = False) -> ViaModelResult:
    """Run the loop into ``out`` (new), or continue it there (``via_model.json`` present)."""
    config.check()
    with folder_lock(out):
        state_path = out / STATE_FILE
        rounds: list[Round] = []
        spent = 0.0
        if state_path.exists():
            recorded = _read_state(state_path)
            if recorded["config"] != _config_data(config):
                raise EvobtError(f"{out} holds a --via-model run of another configuration")
            rounds = [Round(**{**r, "detailed_ci95": tuple(r["detailed_ci95"])}) for r in recorded["rounds"]]
            spent = float(recorded["wall_s"])
            if recorded["status"] == "finished":
                return _result(out, rounds, spent, int(recorded["detailed_episodes"]))
        elif any(path.name != LOCK_NAME for path in out.iterdir()):
            raise EvobtError(f"{out} is not empty and holds no --via-model run")
        return _Loop(config, out, rounds, spent, quiet).run()


def _config_data(config: ViaModelConfig) -> dict[str, Any]:
    return json.loads(json.dumps(asdict(config)))


def _read_state(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise EvobtError(f"{path} is unreadable ({type(exc).__name__}); the loop cannot continue from it") from None


class _Loop:
    def __init__(self, config: ViaModelConfig, out: Path, rounds: list[Round], spent: float, quiet: bool) -> None:
        self.config = config
        self.out = out
        self.rounds = rounds
        self.quiet = quiet
        self.started = time.monotonic() - spent
        self.detailed = DetailedTask(config.task, config.options)
        self.task = self.detailed.load()
        self.shape = self.task.model_shape(config.faults)  # type: ignore[attr-defined]
        self.episodes = EpisodeFile(out / EPISODES_FILE)
        self.stream_seed = fit_seed(config.seed)

    def tell(self, line: str) -> None:
        if not self.quiet:
            print(line, file=sys.stderr, flush=True)

    def run(self) -> ViaModelResult:
        config = self.config
        logs = self.episodes.read()
        self._save("running", len(logs))  # from the start, the folder says what it holds: --resume finds it
        guides = guiding_trees(self.task, config.faults, self.shape.default_pool)
        if len(logs) < config.first_episodes:
            jobs = schedule(guides, self.task.pools[self.shape.default_pool].leaves, config.first_episodes)
            fresh = record_episodes(self.detailed, config.faults, jobs[len(logs):], self.stream_seed, config.workers)
            self.episodes.append(fresh)
            logs += fresh
            self.tell(f"explored: {len(logs)} detailed episodes of {config.task!r} at {config.faults!r}")
        while True:
            number = len(self.rounds) + 1
            left = config.budget - len(logs)
            if left <= 0 or (self.rounds and self.rounds[-1].holds):
                break
            self.rounds.append(self._round(number, logs, guides, min(left, config.confirm_episodes)))
            self._save("running", len(logs))
        self._save("finished", len(logs))
        return _result(self.out, self.rounds, time.monotonic() - self.started, len(logs))

    def _round(self, number: int, logs: list[EpisodeLog], guides: list[Tree], confirm: int) -> Round:
        """Fit, learn, confirm and probe; a round cut short is taken up where it stopped:
        its model is the one it saved (fitted to the episodes it had), its learning run
        resumes, and its detailed episodes already recorded are not played again."""
        config = self.config
        began = time.monotonic()
        folder = self.out / f"round-{number}"
        model_path = folder / "model.json"
        if model_path.exists():
            model = load_model(model_path)
        else:
            model = fit_model(self.shape, logs, source_of(self.detailed, config.faults, config.seed))
            save_model(model, model_path)
        size = int(model.source["episodes"])
        run = folder / "run"
        seeds = list(dict.fromkeys([*map(tree_to_text, guides), *(r.tree for r in self.rounds)]))
        values = {**config.learn_values, "task": f"model:{model_path}", "faults": config.faults,
                  "seed": config.seed, "workers": config.workers, "initial_trees": seeds}
        if (run / "final.json").exists():
            pass
        elif (run / "config.toml").exists():
            resume(run, quiet=True)
        else:
            learn(make_config(values), run, quiet=True)
        best = json.loads((run / "best.json").read_text())
        tree: Tree = tuple(best["tokens"])
        model_success = float(json.loads((run / "final.json").read_text())["success_rate"])
        fitted = FittedTask(model)
        played = [fitted.play(tree, RandomStream.for_episode(self.stream_seed, k)) for k in range(FALLBACK_EPISODES)]
        steps = sum(p.steps for p in played)
        fallback_share = sum(p.fallback_steps for p in played) / steps if steps else 0.0
        confirmation = self._played(logs, [(tree, size + k) for k in range(confirm)])
        successes = sum(log.completed for log in confirmation)
        rate = successes / len(confirmation)
        holds = within(rate, config.target, 0.0) and within(rate, model_success, config.slack)
        if not holds:
            probes = min(config.probe_episodes, config.budget - size - confirm)
            actions = [leaf for leaf in self.task.pools[self.shape.default_pool].leaves if not leaf.endswith("?")]
            stream = RandomStream.for_episode(self.stream_seed ^ PROBE_SALT, number)
            self._played(logs, [(probe(tree, actions, stream), size + confirm + k) for k in range(probes)])
        result = Round(number, size, len(model.states), len(model.transitions), tree_to_text(tree),
                       model_success, rate, wilson_interval(successes, len(confirmation)), holds,
                       round(time.monotonic() - began, 3), round(fallback_share, 4))
        self.tell(f"round {number}: model of {result.detailed_episodes} detailed episodes ({result.states} states); "
                  f"learned {result.tree} (model success {model_success:.3f}); in {config.task!r} {successes}/"
                  f"{len(confirmation)}: {'holds' if holds else 'does not hold'}")
        return result

    def _played(self, logs: list[EpisodeLog], jobs: list[tuple[Tree, int]]) -> list[EpisodeLog]:
        """The episodes of ``jobs`` (whose indices follow on from the data), those not yet
        recorded played now and appended."""
        if not jobs:
            return []
        first = jobs[0][1]
        missing = [job for job in jobs if job[1] >= len(logs)]
        fresh = record_episodes(self.detailed, self.config.faults, missing, self.stream_seed, self.config.workers)
        self.episodes.append(fresh)
        logs += fresh
        return logs[first:first + len(jobs)]

    def _save(self, status: str, detailed_episodes: int) -> None:
        wall = time.monotonic() - self.started
        best = _best(self.rounds)
        state = {"status": status, "config": _config_data(self.config), "detailed_episodes": detailed_episodes,
                 "wall_s": round(wall, 3), "rounds": [asdict(r) for r in self.rounds],
                 "tree": best.tree if best else None}
        _write(self.out / STATE_FILE, json.dumps(state, indent=1) + "\n")
        lines = [ROUNDS_HEADER] + [
            f"{r.number}\t{r.detailed_episodes}\t{r.states}\t{r.pairs}\t{r.model_success:.4f}\t{r.fallback_share:.4f}\t"
            f"{r.detailed_success:.4f}\t{int(r.holds)}\t{r.wall_s:.1f}\t{r.tree}\n" for r in self.rounds]
        _write(self.out / ROUNDS_FILE, "".join(lines))
        if best is not None:
            _write(self.out / "best.json", json.dumps({
                "tokens": best.tree.split(), "text": best.tree, "detailed_success": best.detailed_success,
                "detailed_ci95": list(best.detailed_ci95), "holds": best.holds, "round": best.number,
            }, indent=2) + "\n")


def _best(rounds: list[Round]) -> Round | None:
    """The tree that held, else the one that did best in detail (the later of equals)."""
    if not rounds:
        return None
    held = [r for r in rounds if r.holds]
    return held[-1] if held else max(reversed(rounds), key=lambda r: r.detailed_success)


def _result(out: Path, rounds: list[Round], wall: float, detailed_episodes: int) -> ViaModelResult:
    best = _best(rounds)
    if best is None:
        raise EvobtError(f"{out}: the loop ended before its first round")
    return ViaModelResult(out, best.tree, best.detailed_success, best.holds, rounds, detailed_episodes, wall)


def _write(path: Path, text: str) -> None:
    temporary = path.with_name(path.name + ".part")
    temporary.write_text(text)
    temporary.replace(path)
