"""The fitted model: what detailed episodes record, the model counted from them, its file,
and the task that plays it (the state machine stands in for a detailed task: it is cheap,
and a model fitted to it must give back what it does)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from evobt.engine.status import Status
from evobt.errors import EvobtError
from evobt.genome.forms import tokens_from_text
from evobt.rng import RandomStream
from evobt.stats import rank_correlation, ranks
from evobt.tasks.check import check_task
from evobt.tasks.fitted.model import fit_model, load_model, model_to_data, restart_rule, save_model
from evobt.tasks.fitted.record import EpisodeLog, Observation, PartLog, RecordingLeaf
from evobt.tasks.fitted.task import FittedTask
from evobt.tasks.pickplace.abstract import FEATURES
from evobt.tasks.pickplace.task import PickPlaceTask
from evobt.tasks.registry import load_task

FIG1 = tokens_from_text(
    "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
)
F = {name: index for index, name in enumerate(FEATURES)}


def _logs(task: PickPlaceTask, faults: str, trees: list, episodes: int, seed: int = 1) -> list[EpisodeLog]:
    return [task.record_episode(trees[k % len(trees)], faults, RandomStream.for_episode(seed, k))
            for k in range(episodes)]


@pytest.fixture(scope="module")
def deterministic_model():
    task = PickPlaceTask()
    return fit_model(task.model_shape("deterministic"), _logs(task, "deterministic", [FIG1], 3),
                     {"task": "pickplace", "faults": "deterministic"})


# ----- recording -----


class _Toggle:
    """An action of two acting ticks that changes the world on its first: a place that sets
    the cube down before it reports."""

    def __init__(self, world: dict) -> None:
        self.world = world
        self.memory = None
        self.acted = 0

    def initialise(self) -> None:
        if self.world["x"] == 0:
            self.memory = None

    def update(self) -> Status:
        if self.memory is None:
            self.memory = Status.RUNNING
        elif self.memory == Status.RUNNING:
            self.acted += 1
            self.world["t"] += 1.0
            if self.acted == 1:
                self.world["x"] = 1
            else:
                self.memory = Status.SUCCESS
        return self.memory


def test_a_run_that_changes_the_state_half_way_is_recorded_as_two_steps_and_restarts_are_counted() -> None:
    world = {"x": 0, "t": 0.0}

    def observe() -> Observation:
        return Observation((world["x"],), 0.0, world["x"] == 1, world["t"])

    part = PartLog(observe())
    leaf = RecordingLeaf("toggle", _Toggle(world), observe, part)
    statuses = [Status.INVALID]
    for _ in range(4):
        if statuses[-1] != Status.RUNNING:  # as the engine's leaf does
            leaf.initialise()
        statuses.append(leaf.update())
    statuses.pop(0)
    assert statuses == [Status.RUNNING, Status.RUNNING, Status.SUCCESS, Status.SUCCESS]
    first, second = part.steps
    assert (first.before, first.result, first.after, first.ticks, first.time) == ((0,), Status.RUNNING, (1,), 1, 1.0)
    assert (second.before, second.result, second.after, second.ticks) == ((1,), Status.SUCCESS, (1,), 1)
    assert part.launches == {("toggle", ()): 1}
    assert part.restarts == {((1,), "toggle", False): 1}  # ticked anew holding its result: kept


def test_a_state_machine_episode_records_each_action_in_order_with_its_outcome() -> None:
    log = PickPlaceTask().record_episode(FIG1, "deterministic", RandomStream.for_episode(3, 0))
    part = log.parts[0]
    acted = [step.action for step in part.steps]
    assert acted == ["localise", "up", "tuck", "move_pick0", "down", "pick", "up", "move_place", "down", "place"]
    assert all(step.result == Status.SUCCESS for step in part.steps)
    pick = part.steps[5]
    assert (pick.before[F["have_block?"]], pick.after[F["have_block?"]], pick.after[F["held"]]) == (0, 1, 0)
    assert part.steps[3].after[F["place"]] == 1 and part.steps[7].after[F["place"]] == 4
    assert log.completed and part.end is not None and part.end.completed
    assert EpisodeLog.from_data(json.loads(json.dumps(log.as_data()))).as_data() == log.as_data()


# ----- fitting -----


def test_the_restart_rules_and_flags_found_are_the_state_machine_s_own(deterministic_model) -> None:
    rules = deterministic_model.restart_rules
    assert rules["localise"] == ((F["localised?"], 1),)
    assert rules["pick"] == ((F["have_block?"], 1),)
    assert rules["move_pick0"] == ((F["place"], 1),)
    assert set(rules["up"]) == {(F["head"], 1), (F["manipulating"], 1)}  # up stays done while an arm action runs
    assert set(rules["down"]) == {(F["head"], 0), (F["moving"], 1)}
    assert rules["stretch"] is None  # never seen to act: it always runs again
    assert deterministic_model.launches["move_place"] == ((F["moving"], 1),)
    assert deterministic_model.launches["pick"] == ((F["manipulating"], 1),)


def test_a_restart_rule_is_the_smallest_set_that_agrees_with_the_restarts_seen() -> None:
    features = ("goal", "other", "flag")
    successes = [((0, 0, 0), (1, 1, 0)), ((0, 1, 0), (1, 1, 0))]
    assert restart_rule(successes, [], features, ()) == ((0, 1),)  # 'other' was never changed to 1 by all
    restarts = [((0, 1, 1), False, 5), ((0, 1, 0), True, 5), ((1, 0, 0), False, 5)]
    assert restart_rule(successes, restarts, features, (), flags=[(2, 1)]) == ((0, 1), (2, 1))
    assert restart_rule([], restarts, features, ()) is None


def test_a_model_of_the_deterministic_state_machine_plays_its_episodes_again(deterministic_model) -> None:
    fitted = FittedTask(deterministic_model)
    machine = PickPlaceTask()
    for k in range(3):
        mine = fitted.play(FIG1, RandomStream.for_episode(9, k))
        theirs = machine.score_episode(FIG1, "deterministic", RandomStream.for_episode(9, k))
        assert mine.outcome.completed and theirs.completed
        assert mine.outcome.time == pytest.approx(theirs.time, rel=0.01)  # a move takes the mean of its times
        assert mine.outcome.fitness == pytest.approx(theirs.fitness, abs=0.5)
        assert mine.fallback_steps == 0
    assert fitted.noise_free("deterministic")


def test_a_pair_never_seen_stalls_to_the_last_tick_changing_nothing_and_is_counted(deterministic_model) -> None:
    fitted = FittedTask(deterministic_model)
    episode = fitted.play(tokens_from_text("s( move_place place )"), RandomStream.for_episode(1, 0))
    assert not episode.outcome.completed
    assert episode.outcome.ticks == deterministic_model.limits.max_ticks  # no result, so no early end
    assert episode.fallback_steps == episode.steps == episode.outcome.ticks - 1  # the Fig. 1 tree never did this
    moves = [o for (_, a), outs in deterministic_model.transitions.items() if a == "move_place" for o in outs]
    per_tick = sum(o.time * o.count for o in moves) / sum(o.ticks * o.count for o in moves)
    start_time = next(iter(deterministic_model.starts[0].values()))[1]
    assert episode.outcome.time == pytest.approx(start_time + per_tick * episode.steps)


def test_a_fitted_model_of_stoch3_is_close_to_the_state_machine_on_its_trees() -> None:
    task = PickPlaceTask()
    model = fit_model(task.model_shape("stoch3"), _logs(task, "stoch3", [FIG1], 300), {"faults": "stoch3"})
    fitted = FittedTask(model)
    assert not fitted.noise_free("stoch3")
    mine = [fitted.score_episode(FIG1, "stoch3", RandomStream.for_episode(5, k)).completed for k in range(400)]
    theirs = [task.score_episode(FIG1, "stoch3", RandomStream.for_episode(5, k)).completed for k in range(400)]
    assert abs(sum(mine) - sum(theirs)) / 400 < 0.05


# ----- the task and its file -----


def test_a_model_file_round_trips_and_loads_as_a_task_that_passes_its_check(deterministic_model, tmp_path) -> None:
    path = tmp_path / "model.json"
    save_model(deterministic_model, path)
    assert model_to_data(load_model(path)) == model_to_data(deterministic_model)
    task = load_task(f"model:{path}")
    assert check_task(task) == []
    assert task.fault_levels.keys() == {"deterministic"}
    stream = RandomStream.for_episode(2, 4)
    again = RandomStream.for_episode(2, 4)
    on_nodes = task.score_episode_on_nodes(FIG1, "deterministic", again)
    assert task.score_episode(FIG1, "deterministic", stream) == on_nodes


@pytest.mark.parametrize(
    ("edit", "problem"),
    [
        (lambda d: "{not json", "is not JSON"),
        (lambda d: {**d, "format": "other/1"}, "not an evobt model"),
        (lambda d: {**d, "states": [{**d["states"][0], "state": [0, 1]}]}, "a state should be 17 integers"),
        (lambda d: {**d, "states": [{**d["states"][0], "count": -3}]}, "'count' should be a positive integer"),
        (lambda d: {**d, "states": [{**d["states"][0], "completed": 1.7}]}, "share from 0 to 1"),
        (lambda d: {**d, "transitions": [{**d["transitions"][0], "action": "fly"}]}, "unknown action 'fly'"),
        (lambda d: {k: v for k, v in d.items() if k != "weights"}, "malformed (missing 'weights')"),
        (lambda d: {**d, "transitions": [{**d["transitions"][0], "outcomes": [
            {**d["transitions"][0]["outcomes"][0], "result": "maybe"}]}]}, "result should be one of"),
    ],
)
def test_a_bad_model_file_is_one_line_that_names_the_problem(deterministic_model, tmp_path, edit, problem) -> None:
    path = tmp_path / "bad.json"
    edited = edit(model_to_data(deterministic_model))
    path.write_text(edited if isinstance(edited, str) else json.dumps(edited))
    with pytest.raises(EvobtError, match="model") as caught:
        load_task(f"model:{path}")
    assert problem in str(caught.value) and "\n" not in str(caught.value)


def test_a_model_task_refuses_options_and_a_missing_file(tmp_path: Path) -> None:
    with pytest.raises(EvobtError, match="takes no scenario"):
        load_task(f"model:{tmp_path}/m.json", scenario=3)
    with pytest.raises(EvobtError, match="cannot read model"):
        load_task(f"model:{tmp_path}/m.json")


# ----- rank correlation -----


def test_rank_correlation_is_spearman_s_with_tied_ranks() -> None:
    assert ranks([3.0, 1.0, 3.0, 2.0]) == [3.5, 1.0, 3.5, 2.0]
    assert rank_correlation([1, 2, 3, 4], [10, 20, 30, 400]) == pytest.approx(1.0)
    assert rank_correlation([1, 2, 3, 4], [4, 3, 2, 1]) == pytest.approx(-1.0)
    assert rank_correlation([1, 2, 3], [5, 5, 5]) == 0.0
    assert rank_correlation([1, 2, 3, 4], [1, 3, 2, 4]) == pytest.approx(0.8)


# ----- the compiled loop -----


def test_the_compiled_loop_plays_every_episode_as_the_python_behaviors_and_the_node_engine() -> None:
    from evobt.tasks.check import random_trees

    task = PickPlaceTask()
    model = fit_model(task.model_shape("stoch3"), _logs(task, "stoch3", [FIG1] + random_trees(
        task.pools["scenario1"].leaves, 40, seed=5), 200), {"faults": "stoch3"})
    fitted = FittedTask(model)
    if fitted._machine is None:
        pytest.skip("the compiled fitted-model loop is not built here")
    trees = [FIG1] + random_trees(task.pools["scenario1"].leaves, 60, seed=8)
    for tree in trees:
        for k in range(8):
            compiled = fitted.play(tree, RandomStream.for_episode(4, k), compiled=True)
            python = fitted.play(tree, RandomStream.for_episode(4, k), compiled=False)
            assert compiled == python == fitted.play(tree, RandomStream.for_episode(4, k), on_nodes=True)
    stream = RandomStream.for_episode(4, 0)
    fitted.play(FIG1, stream, compiled=True)
    again = RandomStream.for_episode(4, 0)
    fitted.play(FIG1, again, compiled=False)
    assert stream.state == again.state  # the same draws, to the last


def test_a_fitted_task_pickles_to_a_worker_and_plays_the_same() -> None:
    import pickle

    task = PickPlaceTask()
    fitted = FittedTask(fit_model(task.model_shape("stoch3"), _logs(task, "stoch3", [FIG1], 30), {"faults": "stoch3"}))
    copy = pickle.loads(pickle.dumps(fitted))
    assert [copy.score_episode(FIG1, "stoch3", RandomStream.for_episode(1, k)) for k in range(20)] == [
        fitted.score_episode(FIG1, "stoch3", RandomStream.for_episode(1, k)) for k in range(20)]
