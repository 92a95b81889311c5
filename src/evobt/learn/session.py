"""A learning run in its folder: start or resume, evolve, checkpoint, write results.

Run folder layout::

    config.toml      the full effective configuration (reusable with --config)
    meta.json        seed, versions, start and end times, status, where initial trees came from
    log.csv          one row per generation
    history.tsv      the best tree each time it changes: generation, episodes, tree
    best.json        the best tree of the last population
    curve.png        best fitness against episodes
    tree.png         a picture of the best tree
    final.json       the best tree re-scored on fresh episodes, with a 95 % interval
    checkpoint/      snapshot(s) and, while the run is unfinished, genomes.bin, for --resume; the
                     newest names the trees the search holds (read by ``--init DIR``)
"""

from __future__ import annotations

import json
import platform
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import tomli_w

from evobt.errors import EvobtError
from evobt.evaluate.scoring import make_task_scorer
from evobt.evaluate.workers import WorkerScorer, make_run_scorer
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree
from evobt.gp.cache import ENTRIES_KEPT, FitnessCache
from evobt.gp.config import EXECUTION_FIELDS, LearnConfig, load_config_file, make_config, same_run
from evobt.gp.search import Conclusion, GenerationRecord, SearchState
from evobt.gp.searches import make_search
from evobt.gp.structure import StructureChecker
from evobt.learn import checkpoint
from evobt.learn.completion import final_warning
from evobt.learn.files import atomic_write_text
from evobt.learn.lock import folder_lock
from evobt.learn.outputs import CurvePoint, write_best, write_curve, write_final, write_tree_picture
from evobt.learn.progress import Progress
from evobt.learn.stones import with_stepping_stones
from evobt.rng import RandomStream, mix64
from evobt.version import __version__

LOG_HEADER = "generation,episodes,best_fitness,mean_fitness,best_length,wall_s\n"
HISTORY_HEADER = "generation\tepisodes\ttree\n"
FINAL_SEED_SALT = 0x5EED_F1A1


@dataclass
class RunResult:
    folder: Path
    best_text: str
    best_fitness: float
    generations: int
    episodes: int
    finished: bool
    interval: tuple[float, float] | None = None


def final_episode_seed(seed: int) -> int:
    """The seed of the fresh episodes that re-score the best tree (never used in learning)."""
    return mix64(seed ^ FINAL_SEED_SALT) >> 1


def _log_line(record: GenerationRecord) -> str:
    return (
        f"{record.generation},{record.episodes},{record.best_fitness!r},{record.mean_fitness!r},"
        f"{record.best_length},{record.wall_s:.3f}\n"
    )


class RunFolder:
    """Paths and writes of one run folder."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.checkpoints = path / "checkpoint"
        self.log = path / "log.csv"
        self.history = path / "history.tsv"
        self.meta = path / "meta.json"
        self.config = path / "config.toml"

    def holds_run(self) -> bool:
        return self.config.exists() or self.checkpoints.exists()

    def create(self) -> None:
        try:
            self.checkpoints.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise EvobtError(f"cannot create {self.checkpoints}: {exc.strerror or exc}") from None

    def write_meta(self, meta: dict[str, object]) -> None:
        atomic_write_text(self.meta, json.dumps(meta, indent=2) + "\n")

    def read_meta(self) -> dict[str, object]:
        try:
            return json.loads(self.meta.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            return {}


class LearningSession:
    """Drives one search (:mod:`evobt.gp.searches`) for one folder, with checkpoints and outputs."""

    def __init__(
        self,
        config: LearnConfig,
        folder: RunFolder,
        *,
        engine: str = "auto",
        quiet: bool = False,
        checkpoint_generations: int = 100,
        checkpoint_seconds: float = 10.0,
        on_generation: Callable[[SearchState], None] | None = None,
        spent_before_s: float = 0.0,
    ) -> None:
        """``spent_before_s``: wall seconds the run took before this session (its stepping
        stones), counted in its wall time and its time limit."""
        self.config = config
        self.folder = folder
        self.engine = engine
        self.quiet = quiet
        self.checkpoint_generations = checkpoint_generations
        self.checkpoint_seconds = checkpoint_seconds
        self.on_generation = on_generation
        self.task = config.load_task()
        if config.confirm_in:
            from evobt.learn.detailed_play import detailed_task

            detailed_task(config)  # a detailed simulator that cannot play the run's trees: refused before any work
        vocabulary = self.task.pools[config.pool].vocabulary
        self.scorer = make_run_scorer(config, self.task, engine)
        self.search = make_search(config, vocabulary.conditions, vocabulary.actions, self.scorer)
        self.tokens = [SEQUENCE, FALLBACK, UP, *vocabulary.conditions, *vocabulary.actions]
        self.genomes = checkpoint.GenomeFile(folder.checkpoints / checkpoint.GENOMES, self.tokens)
        self.points: list[CurvePoint] = []
        self._wall_before = spent_before_s
        self._started = time.monotonic()
        self.log = checkpoint.AppendOnlyFile(folder.log)
        self.history = checkpoint.AppendOnlyFile(folder.history)
        self._last_best: tuple[str, ...] = ()
        self.confirmation: dict[str, Any] | None = None
        """What the confirmation in a detailed simulator found (``confirm_in``), once made."""

    # ----- starting -----

    def _clock(self) -> float:
        return self._wall_before + time.monotonic() - self._started

    def start_new(self, init_sources: Sequence[str] = (), stones: dict[str, Any] | None = None) -> SearchState:
        """Generation 0 in a fresh folder; ``init_sources`` (where the configuration's
        initial trees came from) and ``stones`` (what the stepping stones search did, if it
        gave them) go into ``meta.json`` as a record only."""
        self.folder.create()
        atomic_write_text(self.folder.config, tomli_w.dumps(self.config.to_dict()))
        meta = self._meta("running")
        if init_sources:
            meta["init_sources"] = list(init_sources)
        if stones is not None:
            meta["stepping_stones"] = stones
        warning = self._random_trees_warning()
        if warning:
            meta["warnings"] = [warning]
            if not self.quiet:
                print(warning, file=sys.stderr)
        self.folder.write_meta(meta)
        for stale in (checkpoint.GENOMES, checkpoint.CURRENT, checkpoint.PREVIOUS):
            (self.folder.checkpoints / stale).unlink(missing_ok=True)
        atomic_write_text(self.folder.log, LOG_HEADER)
        self.log.size = len(LOG_HEADER)
        atomic_write_text(self.folder.history, HISTORY_HEADER)
        self.history.size = len(HISTORY_HEADER)
        state = self.search.start(self._clock)
        self._after_generation(state)
        self._checkpoint(state)
        return state

    def _random_trees_warning(self) -> str | None:
        """The pre-start check (:func:`evobt.learn.completion.random_trees_check`), for a run
        whose first generation is random trees only."""
        from evobt.learn.completion import random_trees_check

        starts_from_plan = self.config.start_from_plan and getattr(self.task, "planning_model", None) is not None
        if self.config.initial_trees or starts_from_plan:
            return None
        return random_trees_check(self.config, self.task)

    def resume(self) -> SearchState:
        snapshot, used = checkpoint.read_snapshot(self.folder.checkpoints)
        if not same_run(snapshot.config, self.config):
            raise EvobtError(f"{self.folder.path}: config.toml does not match the checkpoint")
        log_data = _checkpointed_prefix(self.folder.log, snapshot.log_bytes)
        self.tokens = snapshot.tokens
        self.genomes = checkpoint.GenomeFile(self.folder.checkpoints / checkpoint.GENOMES, self.tokens)
        scored, entries = self.genomes.load(*snapshot.genomes) if snapshot.genomes is not None else ([], [])
        history_data = _checkpointed_prefix(self.folder.history, snapshot.history_bytes)
        self.log.cut_to(snapshot.log_bytes)
        self.history.cut_to(snapshot.history_bytes)
        self._last_best = _last_history_tree(history_data.decode())
        self.points = _points_from_log(log_data.decode())
        cache = FitnessCache(self.search.scorer, self.config.reevaluates)
        cache.restore_scored(scored)
        cache.restore_entries(entries)
        cache.restore_entries(snapshot.live)
        cache.episodes = snapshot.episodes
        rng = RandomStream(snapshot.rng_state)
        self._wall_before = snapshot.wall_s
        self._started = time.monotonic()
        if not self.quiet:
            print(
                f"resuming {self.folder.path} from checkpoint/{used} at generation {snapshot.generation}",
                file=sys.stderr,
            )
        meta = self.folder.read_meta()
        meta["status"] = "running"
        self.folder.write_meta(meta)
        try:
            return self.search.load(snapshot.search, snapshot.generation, rng, cache)
        except (KeyError, TypeError, ValueError, IndexError) as exc:
            raise EvobtError(f"{self.folder.path}: the checkpoint's search state is damaged ({exc})") from None

    # ----- running -----

    def _bound_memory(self, state: SearchState) -> None:
        """Forget the entries of the genomes that left the search for good, once there are many."""
        cache = state.cache
        if len(cache.counts) > ENTRIES_KEPT:
            keep = set(self.search.live_trees(state))
            keep.update(self.search.may_return(cache.counts))
            cache.forget(keep)

    def _after_generation(self, state: SearchState) -> None:
        self._bound_memory(state)
        record = state.records[-1]
        state.records.clear()
        self.log.add_lines([_log_line(record)])
        if state.best_tree != self._last_best:
            self._last_best = state.best_tree
            self.history.add_lines([f"{record.generation}\t{record.episodes}\t{' '.join(state.best_tree)}\n"])
        self.points.append(CurvePoint(record.episodes, record.best_fitness))
        if self.on_generation is not None:
            self.on_generation(state)

    def _record_genomes(self, cache: FitnessCache) -> tuple[int, str]:
        """Append the genomes evaluated since the last checkpoint to ``genomes.bin``: the
        whole entries of those the search may come back to, the keys of the others."""
        touched = cache.touched
        returning = self.search.may_return(touched)
        self.genomes.add_entries((genome, *cache.entry(genome)) for genome in returning)
        self.genomes.add_keys(touched.difference(returning))
        self.genomes.flush()
        touched.clear()
        return self.genomes.size, self.genomes.digest.hexdigest()

    def _checkpoint(self, state: SearchState, final: bool = False) -> None:
        """A snapshot; ``final`` (the search has finished, nothing more is bred) needs no
        genome file, so ``genomes.bin`` and the previous snapshot are removed after it."""
        cache = state.cache
        genomes = None if final else self._record_genomes(cache)
        self.log.flush()
        self.history.flush()
        live = dict.fromkeys(self.search.live_trees(state))
        snapshot = checkpoint.Snapshot(
            generation=state.generation,
            search=self.search.save(state),
            rng_state=state.rng.state,
            episodes=cache.episodes,
            live=[(tree, *cache.entry(tree)) for tree in live],
            tokens=self.tokens,
            genomes=genomes,
            log_bytes=self.log.size,
            history_bytes=self.history.size,
            wall_s=self._clock(),
            config=self.config.to_dict(),
        )
        checkpoint.write_snapshot(self.folder.checkpoints, snapshot)
        if final:
            for name in (checkpoint.PREVIOUS, checkpoint.GENOMES):
                (self.folder.checkpoints / name).unlink(missing_ok=True)

    def run(self, state: SearchState) -> RunResult:
        """Evolve to the end, then conclude; the workers end with the run, however it ends."""
        try:
            return self._run(state)
        finally:
            self.close()

    def start_workers(self) -> None:
        """Start the worker processes now, where a task may fail to reach them, so that it
        fails before any work (those of the compiled evaluator start when a batch needs them)."""
        if isinstance(self.scorer, WorkerScorer) and not _compiled(self.task, self.engine):
            self.scorer.workers.start()

    def close(self) -> None:
        if isinstance(self.scorer, WorkerScorer):
            self.scorer.workers.close()

    def out_of_time(self) -> bool:
        limit = self.config.time_limit_s
        return bool(limit) and self._clock() >= limit

    def _run(self, state: SearchState) -> RunResult:
        """Ctrl-C is honoured between generations, so the checkpoint it leaves is always that
        of a whole generation; during the final choice it stops the run at once (a resumed
        run makes the final choice again)."""
        progress = Progress(
            self.config.generations, enabled=not self.quiet, episode_budget=self.config.episode_budget
        )
        last_checkpoint = time.monotonic()
        timed_out = False
        with _DeferredInterrupt() as interrupt:
            while not self.search.finished(state):
                if self.out_of_time():
                    timed_out = True
                    break
                self.search.step(state, self._clock)
                self._after_generation(state)
                now = time.monotonic()
                due = state.generation % self.checkpoint_generations == 0
                if due or now - last_checkpoint >= self.checkpoint_seconds:
                    self._checkpoint(state)
                    last_checkpoint = now
                progress.update(state.generation, state.cache.episodes, self.search.describe(state))
                if interrupt.requested:
                    progress.close()
                    self._checkpoint(state)
                    self._write_outputs(state, final=False)
                    self._mark_interrupted()
                    raise KeyboardInterrupt
            progress.update(state.generation, state.cache.episodes, self.search.describe(state), force=True)
            progress.close()
            self._checkpoint(state, final=True)
            evolved_s = self._clock()
            confirm_s = 0.0
            try:
                interrupt.raise_now()
                conclusion = self.search.conclude(state, progress.stage, self.out_of_time)
                if self.config.confirm_in:
                    started = self._clock()
                    conclusion = self._confirm_in_detail(conclusion, progress.stage)
                    confirm_s = self._clock() - started
            except KeyboardInterrupt:
                progress.close()
                self._mark_interrupted()
                raise
            progress.close()
        success_rate = self._write_outputs(state, final=True, conclusion=conclusion)
        meta = self.folder.read_meta()
        stop_reason = "time limit reached" if timed_out else self.search.stop_reason(state)
        meta.update(
            status="finished",
            finished=_now(),
            wall_s=round(self._clock(), 3),
            search=self.search.name,
            stop_reason=stop_reason,
            episodes=state.cache.episodes + conclusion.extra_episodes,
        )
        warning = final_warning(self.task, success_rate, self.config.final_episodes, stop_reason)
        if warning:
            meta["warnings"] = [*meta.get("warnings", []), warning]  # type: ignore[misc]
            if progress.enabled:  # the progress line ends on the warning
                progress.stage(warning)
                progress.close()
            elif not self.quiet:
                print(warning, file=sys.stderr)
        meta["evolution_s"] = round(evolved_s, 3)
        if self.config.confirm_in:
            meta["confirm_in_s"] = round(confirm_s, 3)
        if self.config.time_limit_s:
            meta["time_limit_s"] = self.config.time_limit_s
        if isinstance(self.scorer, WorkerScorer):
            meta["workers"] = self.scorer.report()
        self.folder.write_meta(meta)
        return RunResult(
            self.folder.path, " ".join(conclusion.tree), conclusion.fitness, state.generation,
            state.cache.episodes + conclusion.extra_episodes, True, conclusion.interval,
        )

    def _confirm_in_detail(self, conclusion: Conclusion, tell: Callable[[str], None]) -> Conclusion:
        """The reported tree among the final candidates that holds in ``confirm_in`` too
        (:mod:`evobt.learn.confirm`), with its state-machine estimate on the confirmation episodes."""
        from evobt.gp.racing.final_choice import confirmed_estimate
        from evobt.learn.confirm import confirm_in_detail

        vocabulary = self.task.pools[self.config.pool].vocabulary
        checker = StructureChecker(vocabulary.conditions, vocabulary.actions)
        candidates = list(dict.fromkeys([conclusion.tree, *conclusion.runners_up]))
        result = confirm_in_detail(self.config, self.task, candidates, checker, self.engine, tell,
                                   tidied=self._tidying(checker, tell))
        self.confirmation = result.as_dict(self.config.confirm_in_slack)
        chosen = result.chosen.tree
        spent = conclusion.extra_episodes + result.machine_episodes
        if chosen != conclusion.tree:
            estimate = confirmed_estimate(chosen, self.scorer, self.config.confirm_episodes)
            conclusion = replace(estimate, stages=conclusion.stages, runners_up=conclusion.runners_up)
            spent += self.config.confirm_episodes
        stages = {**conclusion.stages, "confirmed_in": self.confirmation}
        return replace(conclusion, extra_episodes=spent, stages=stages)

    def _tidying(self, checker: StructureChecker, tell: Callable[[str], None]) -> Callable[[Tree], Tree]:
        """The run's tidying (``tidy_episodes``) of a tree, on the episodes the reported tree
        was tidied on; the tree itself when the run does not tidy."""
        from evobt.gp.cache import on_common_episodes
        from evobt.gp.racing.final_choice import TIDY_BASE
        from evobt.gp.racing.tidy import tidy
        from evobt.tasks.base import noise_free

        count = self.config.tidy_episodes if not noise_free(self.task, self.config.faults) else 1
        if not self.config.tidy_episodes:
            return lambda tree: tree

        def score_on(trees: Sequence[Tree], base: int, number: int) -> list[list[float]]:
            return [values for values, _ in on_common_episodes(self.scorer, trees, range(base, base + number))]

        return lambda tree: tidy(tree, score_on, checker, base=TIDY_BASE, count=count, tell=tell).tree

    def _mark_interrupted(self) -> None:
        meta = self.folder.read_meta()
        meta.update(status="interrupted", interrupted=_now())
        self.folder.write_meta(meta)

    def _write_outputs(self, state: SearchState, final: bool, conclusion: Conclusion | None = None) -> float:
        """The run's files; with ``final``, final.json too. The share of the fresh episodes
        the reported tree completes (0 before final)."""
        if conclusion is None:
            evaluations = state.cache.evaluations(state.best_tree)
            conclusion = Conclusion(state.best_tree, state.best_fitness, evaluations)
        best = conclusion.tree
        path = self.folder.path
        write_best(path / "best.json", conclusion, state.generation)
        where = f"scenario {self.config.scenario}" if self.config.task == "pickplace" else self.task.name
        title = f"{where}, {self.config.faults}, seed {self.config.seed}"
        write_curve(path / "curve.png", self.points, title)
        write_tree_picture(path / "tree.png", best)
        if final:
            seed = final_episode_seed(self.config.seed)
            score = make_task_scorer(self.task, self.config.faults, seed, self.engine)
            if isinstance(self.scorer, WorkerScorer):
                score = self.scorer.for_stream((self.config.faults, seed), score)
            count = self.config.final_episodes
            values, completed = score([best] * count, range(count))
            write_final(path / "final.json", best, list(values), list(completed), self.config.faults, seed,
                        self.confirmation)
            return sum(completed) / count
        return 0.0

    def _meta(self, status: str) -> dict[str, object]:
        return {
            "seed": self.config.seed,
            "evobt_version": __version__,
            "python": platform.python_version(),
            "platform": platform.platform(),
            "started": _now(),
            "status": status,
        }


class _DeferredInterrupt:
    """Turns SIGINT into a flag while a run is evolving (main thread only)."""

    def __init__(self) -> None:
        self.requested = False
        self.immediate = False
        self._previous: object = None

    def __enter__(self) -> _DeferredInterrupt:
        if threading.current_thread() is threading.main_thread():
            self._previous = signal.signal(signal.SIGINT, self._request)
        return self

    def _request(self, signum: int, frame: object) -> None:
        if self.immediate:
            raise KeyboardInterrupt
        self.requested = True

    def raise_now(self) -> None:
        """From now on Ctrl-C interrupts at once; one already asked for does so here."""
        self.immediate = True
        if self.requested:
            raise KeyboardInterrupt

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)


def _compiled(task: object, engine: str) -> bool:
    """Whether the paper's task is scored by the compiled evaluator (a microsecond an episode)."""
    from evobt.evaluate.evaluators import get_evaluator
    from evobt.tasks.pickplace.task import PickPlaceTask

    return isinstance(task, PickPlaceTask) and get_evaluator(engine).name == "fast"


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _points_from_log(text: str) -> list[CurvePoint]:
    points = []
    for line in text.splitlines()[1:]:
        fields = line.split(",")
        points.append(CurvePoint(int(fields[1]), float(fields[2])))
    return points


def _checkpointed_prefix(path: Path, size: int) -> bytes:
    """The first ``size`` bytes of an append-only file, which the snapshot says it holds."""
    try:
        data = path.read_bytes()[:size]
    except OSError as exc:
        raise EvobtError(f"cannot read {path}: {exc.strerror or exc}") from None
    if len(data) != size:
        raise EvobtError(f"{path} is shorter than the checkpoint says")
    return data


def _last_history_tree(text: str) -> tuple[str, ...]:
    lines = text.splitlines()[1:]
    return tuple(lines[-1].split("\t")[2].split()) if lines else ()


def default_folder(config: LearnConfig) -> Path:
    where = f"scenario{config.scenario}" if config.task == "pickplace" else config.load_task().name
    return Path("runs") / f"{where}-{config.faults}-seed{config.seed}"


def learn(
    config: LearnConfig,
    out: Path | None = None,
    *,
    engine: str = "auto",
    quiet: bool = False,
    checkpoint_generations: int = 100,
    checkpoint_seconds: float = 10.0,
    init_sources: Sequence[str] = (),
) -> RunResult:
    """Run a new learning run into ``out`` (refused if it already holds a run, or another process writes there).

    Generation 0 starts from ``config.initial_trees``; ``init_sources`` says in ``meta.json``
    where they came from.
    """
    folder = RunFolder(out or default_folder(config))
    with folder_lock(folder.path):
        if folder.holds_run():
            raise EvobtError(f"{folder.path} already holds a run; continue it with --resume {folder.path}")
        config, stones = with_stepping_stones(config, quiet)
        session = LearningSession(
            config, folder, engine=engine, quiet=quiet,
            checkpoint_generations=checkpoint_generations, checkpoint_seconds=checkpoint_seconds,
            spent_before_s=float(stones["wall_s"]) if stones else 0.0,
        )
        try:
            session.start_workers()
            state = session.start_new(init_sources, stones)
        except BaseException:
            session.close()
            raise
        return session.run(state)


def resume(
    path: Path,
    *,
    engine: str = "auto",
    quiet: bool = False,
    checkpoint_generations: int = 100,
    checkpoint_seconds: float = 10.0,
    execution: dict[str, Any] | None = None,
) -> RunResult:
    """Continue the run in ``path`` from its newest intact checkpoint (refused if another process writes there).

    ``execution`` may set the fields that say how the run is carried out (``workers``,
    ``executor``, ``ray_address``), which never change what it gives."""
    folder = RunFolder(path)
    if not folder.path.is_dir() or not folder.config.exists():
        raise EvobtError(f"{path} is not a run folder (no config.toml)")
    with folder_lock(folder.path):
        return _resume(
            path, folder, engine=engine, quiet=quiet,
            checkpoint_generations=checkpoint_generations, checkpoint_seconds=checkpoint_seconds,
            execution=execution or {},
        )


def _resume(
    path: Path,
    folder: RunFolder,
    *,
    engine: str,
    quiet: bool,
    checkpoint_generations: int,
    checkpoint_seconds: float,
    execution: dict[str, Any],
) -> RunResult:
    unknown = set(execution) - set(EXECUTION_FIELDS)
    if unknown:
        changed = ", ".join(sorted(unknown))
        raise EvobtError(f"a resumed run may change only {', '.join(EXECUTION_FIELDS)}, not {changed}")
    config = make_config(load_config_file(folder.config))
    if execution:
        config = make_config({**config.to_dict(), **execution})
    if folder.read_meta().get("status") == "finished" and (folder.path / "final.json").exists():
        try:
            best = json.loads((folder.path / "best.json").read_text(encoding="utf-8"))
            text, fitness = str(best["text"]), float(best["fitness"])
        except (OSError, ValueError, KeyError, TypeError):
            raise EvobtError(f"{folder.path / 'best.json'} is damaged") from None
        if not quiet:
            print(f"{path} is already finished", file=sys.stderr)
        return RunResult(folder.path, text, fitness, -1, -1, True)
    session = LearningSession(
        config, folder, engine=engine, quiet=quiet,
        checkpoint_generations=checkpoint_generations, checkpoint_seconds=checkpoint_seconds,
    )
    try:
        session.start_workers()
        state = session.resume()
    except BaseException:
        session.close()
        raise
    return session.run(state)
