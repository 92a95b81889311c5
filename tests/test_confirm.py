"""Confirmation in a detailed simulator (``confirm_in``): the final candidates played there
too, given up as soon as they cannot hold, the first that holds clearly reported, a repair
of up to a few edits when none does, the tree that lost least when every one holds only at
the line, and what final.json records.

The detailed simulator here is a task of the tests' own, the paper's task where a tree
with two ``localise`` leaves never completes (as a second turn of the base sweeps the
cubes off the goal in MuJoCo); MuJoCo itself is confirmed in in ``test_mujoco_task.py``.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from evobt.errors import EvobtError
from evobt.gp.config import make_config
from evobt.gp.racing.neighbours import neighbours
from evobt.gp.structure import StructureChecker
from evobt.learn import learn
from evobt.learn.confirm import confirm_in_detail
from evobt.learn.detailed_play import CHUNK, Checked, Confirmer, Side, levels_checked, successes_needed, verdict
from evobt.learn.repair import distinct, ranked_edits, screen
from evobt.rng import RandomStream
from evobt.tasks.base import EpisodeOutcome
from evobt.tasks.pickplace.task import PickPlaceTask
from support import run_cli

FIG1_TEXT = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"
FIG1 = tuple(FIG1_TEXT.split())
TWICE = FIG1[:3] + ("localise",) + FIG1[3:]


class Sweeping:
    """The paper's task (scenario 1), where a second ``localise`` spoils every episode."""

    name = "sweeping"

    def __init__(self) -> None:
        self.machine = PickPlaceTask(1)
        self.vocabulary = self.machine.vocabulary
        self.pools = self.machine.pools
        self.default_pool = self.machine.default_pool
        self.fault_levels = self.machine.fault_levels
        self.default_faults = self.machine.default_faults

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        if list(tree).count("localise") > 1:
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class Graded(Sweeping):
    """Where a second ``localise`` spoils half the episodes and a third all of them: a tree
    with three needs two edits to hold, and the first edit comes closer."""

    name = "graded"

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        extra = list(tree).count("localise") - 1
        if extra > 1 or (extra == 1 and stream.random() < 0.5):
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class Hopeless(Sweeping):
    """Where no tree completes an episode: only a tree that completes nothing in the state
    machine either would be as good here as there."""

    name = "hopeless"

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)


class Careless(Sweeping):
    """Where every episode fails unless the tree tucks the arm when it holds no cube before
    anything else (``f( have_block? tuck )`` first): two leaves in a new branch, which no
    one-leaf edit adds."""

    name = "careless"
    GUARD = ("f(", "have_block?", "tuck", ")")

    @classmethod
    def guarded(cls, tree) -> bool:  # type: ignore[no-untyped-def]
        return any(tuple(tree[k : k + len(cls.GUARD)]) == cls.GUARD for k in range(len(tree)))

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        if not self.guarded(tree):
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class Rushed(Sweeping):
    """Where every episode fails unless ``localise`` stands once, as the tree's first action
    (as MuJoCo's sweep fails with a cube in hand): a tree that localises twice, the second
    time after the pick, needs the copy it keeps moved too, which no single edit does."""

    name = "rushed"

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        actions = [token for token in tree if token in self.vocabulary.actions]
        if actions.count("localise") != 1 or actions[0] != "localise":
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class Swept(Sweeping):
    """Where every episode fails unless the head is up before the first sweep (``up``
    before ``localise``) and the tree is as long as Fig. 1: only an exchange of the two
    does it, and the state machine plays the two orders all but alike."""

    name = "swept"

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        outcome = self.machine.score_episode(tree, faults, stream)
        actions = [token for token in tree if token in self.vocabulary.actions]
        if len(tree) != len(FIG1) or actions[:2] != ["up", "localise"]:
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class Slipping(Sweeping):
    """Where a tree fails an episode a quarter of the time unless it tucks the arm before
    anything else (Careless's guard), and then never: with a slack of 0.3 an unguarded tree
    holds, at the line."""

    name = "slipping"
    SLIP = 0.25
    SLIP_GUARDED = 0.0

    def score_episode(self, tree, faults: str, stream: RandomStream) -> EpisodeOutcome:  # type: ignore[no-untyped-def]
        slips = stream.random() < (self.SLIP_GUARDED if Careless.guarded(tree) else self.SLIP)
        outcome = self.machine.score_episode(tree, faults, stream)
        if slips:
            return EpisodeOutcome(outcome.fitness - 500.0, False, outcome.time, outcome.ticks)
        return outcome


class SlippingAll(Slipping):
    """Where a guarded tree fails a fifth of the time, on episodes where an unguarded one fails
    too: every tree holds at the line, a guarded one losing less."""

    name = "slipping_all"
    SLIP_GUARDED = 0.2


GUARDED = ("f(", "task_done?", "s(", *Careless.GUARD, *FIG1[3:])
"""Fig. 1 with the arm tucked first when no cube is held."""


def confirming(**values: object):
    config = make_config({"faults": "stoch3", "confirm_in": "test_confirm:Sweeping", "confirm_in_episodes": 10,
                          "workers": 1, **values})
    task = config.load_task()
    vocabulary = task.pools[config.pool].vocabulary
    return config, task, StructureChecker(vocabulary.conditions, vocabulary.actions)


def test_the_first_candidate_that_holds_is_chosen() -> None:
    config, task, checker = confirming()
    result = confirm_in_detail(config, task, [TWICE, FIG1], checker)
    assert result.holds and not result.repaired and result.chosen.tree == FIG1
    assert [checked.tree for checked in result.tried] == [TWICE, FIG1]
    assert result.levels == ("deterministic", "stoch3")
    first, second = result.tried
    assert first.detailed["stoch3"].rate == 0.0 and not first.holds(config.confirm_in_slack)
    assert second.detailed["deterministic"].rate == 1.0 and second.machine["deterministic"].episodes == 1000
    # the first is given up after one chunk: 4 failures of 10 where holding allows 1
    assert first.given_up and first.detailed["deterministic"].episodes == CHUNK
    assert first.detailed["stoch3"].episodes == 0
    assert result.detailed_episodes == CHUNK + 2 * 10


def test_holding_needs_the_state_machine_s_rate_less_the_slack() -> None:
    assert successes_needed(1.0, 0.1, 20) == 18
    assert successes_needed(0.97, 0.1, 20) == 18  # 17/20 = 0.85 < 0.87
    assert successes_needed(0.5, 0.1, 10) == 4
    assert successes_needed(0.05, 0.1, 10) == 0


def test_holding_clearly_allows_half_the_slack_at_every_level() -> None:
    def checked(detailed_successes: int) -> Checked:
        return Checked(FIG1, machine={"deterministic": Side(1000, 1000), "stoch3": Side(970, 1000)},
                       detailed={"deterministic": Side(60, 60), "stoch3": Side(detailed_successes, 100)})

    assert checked(88).holds(0.1) and not checked(88).holds_clearly(0.1)  # 0.09 lost of 0.1
    assert checked(92).holds_clearly(0.1)  # 0.05 lost
    assert not checked(91).holds_clearly(0.1) and not checked(86).holds(0.1)
    assert checked(88).margin() == pytest.approx(-0.09)


def test_a_level_is_decided_once_its_interval_clears_the_rate_to_reach() -> None:
    # all successes against a state machine's 1.0: the interval's low end passes 0.9 at 35
    assert verdict(Side(34, 34), 1.0, 0.1, 60) is None
    assert verdict(Side(35, 35), 1.0, 0.1, 60) is True
    # two failures of four against 1.0: the interval's high end (0.85) is below 0.9
    assert verdict(Side(2, 4), 1.0, 0.1, 60) is False
    assert verdict(Side(3, 4), 1.0, 0.1, 60) is None
    # near 0.5, twenty episodes do not decide; sixty decide by the rate
    assert verdict(Side(9, 20), 0.55, 0.1, 60) is None
    assert verdict(Side(27, 60), 0.55, 0.1, 60) is True and verdict(Side(26, 60), 0.55, 0.1, 60) is False
    # clearly above a low state-machine rate: decided after a few episodes
    assert verdict(Side(8, 8), 0.5, 0.1, 60) is True
    # when the episodes left cannot lift it to the rate, it cannot hold, whatever the interval
    assert verdict(Side(13, 20), 1.0, 0.1, 20) is False and verdict(Side(18, 20), 1.0, 0.1, 20) is True


def slipping(name: str, **values: object):
    return confirming(confirm_in=f"test_confirm:{name}", faults="deterministic", confirm_in_episodes=60,
                      confirm_in_slack=0.3, **values)


def test_a_candidate_that_holds_at_the_line_gives_way_to_one_that_holds_clearly() -> None:
    config, task, checker = slipping("Slipping")
    result = confirm_in_detail(config, task, [FIG1, GUARDED], checker)
    first, second = result.tried
    slack = config.confirm_in_slack
    assert 0.7 <= first.detailed["deterministic"].rate < 0.85 and first.machine["deterministic"].rate == 1.0
    assert first.holds(slack) and not first.holds_clearly(slack)
    assert result.chosen is second and second.holds_clearly(slack) and result.holds and not result.repaired
    assert result.as_dict(slack)["tried"][0]["holds_clearly"] is False


def test_where_every_tree_holds_at_the_line_the_one_that_lost_least_is_chosen() -> None:
    config, task, checker = slipping("SlippingAll", confirm_in_repair_episodes=0)
    result = confirm_in_detail(config, task, [FIG1, GUARDED], checker)
    first, second = result.tried
    slack = config.confirm_in_slack
    assert first.holds(slack) and second.holds(slack) and second.margin() > first.margin()
    assert result.chosen is second and result.holds and not result.repaired
    assert not result.chosen.holds_clearly(slack)


def test_a_repair_goes_on_past_a_try_that_holds_at_the_line() -> None:
    config, task, checker = slipping("Slipping", confirm_in_repair_episodes=3000)
    result = confirm_in_detail(config, task, [FIG1], checker)
    slack = config.confirm_in_slack
    assert result.holds and result.repaired and result.chosen.holds_clearly(slack)
    assert Careless.guarded(result.chosen.tree)
    assert any(checked.holds(slack) and not checked.holds_clearly(slack) for checked in result.tried[1:])


def test_when_no_candidate_holds_a_neighbour_that_does_repairs_it() -> None:
    config, task, checker = confirming()
    result = confirm_in_detail(config, task, [TWICE], checker)
    assert result.holds and result.repaired and list(result.chosen.tree).count("localise") == 1
    record = result.as_dict(config.confirm_in_slack)
    assert record["tried"][0]["holds"] is False and record["chosen"]["holds"] is True


def test_a_repair_needing_two_edits_is_found_from_the_edit_that_came_closest() -> None:
    config, task, checker = confirming(confirm_in="test_confirm:Graded", confirm_in_episodes=20)
    thrice = TWICE[:3] + ("localise",) + TWICE[3:]
    result = confirm_in_detail(config, task, [thrice], checker)
    assert result.holds and result.repaired and list(result.chosen.tree).count("localise") == 1
    assert any(list(checked.tree).count("localise") == 2 for checked in result.tried)
    assert result.as_dict(config.confirm_in_slack)["tried"][0]["given_up"] is True


def test_a_repair_may_not_lose_state_machine_success_and_keeps_to_its_budget() -> None:
    config, task, checker = confirming(confirm_in="test_confirm:Hopeless")
    result = confirm_in_detail(config, task, [FIG1], checker)
    first, *repairs = result.tried
    assert not result.holds and not result.repaired and result.chosen.tree == FIG1
    # a broken tree would fail in both simulators alike; it is not even tried
    assert repairs and all(checked.keeps(first, config.confirm_in_slack) for checked in repairs)
    assert all(checked.given_up and sum(side.episodes for side in checked.detailed.values()) == CHUNK
               for checked in result.tried)
    assert len({checked.tree for checked in result.tried}) == len(result.tried)
    config, task, checker = confirming(confirm_in="test_confirm:Hopeless", confirm_in_repair_episodes=8)
    result = confirm_in_detail(config, task, [FIG1], checker)
    assert len(result.tried) == 1 + 8 // CHUNK


def test_a_repair_may_add_a_guarded_action_in_one_step() -> None:
    config, task, checker = confirming(confirm_in="test_confirm:Careless", faults="deterministic")
    result = confirm_in_detail(config, task, [FIG1], checker)
    assert result.holds and result.repaired
    assert Careless.guarded(result.chosen.tree) and len(result.chosen.tree) == len(FIG1) + len(Careless.GUARD)


def test_a_repair_may_put_an_action_that_stands_twice_at_one_place() -> None:
    text = "f( task_done? s( up localise f( have_block? s( tuck move_pick0 ) ) down pick localise move_place place ) )"
    late = tuple(text.split())
    config, task, checker = confirming(confirm_in="test_confirm:Rushed", faults="deterministic")
    result = confirm_in_detail(config, task, [late], checker)
    assert result.holds and result.repaired and result.chosen.tree == FIG1
    # without relocations every edit tried fails alike, so no round comes closer
    assert all(not checked.holds(config.confirm_in_slack) for checked in result.tried[:-1])


def test_a_repair_may_exchange_two_neighbouring_actions() -> None:
    config, task, checker = confirming(confirm_in="test_confirm:Swept")
    swapped = FIG1[:3] + ("up", "localise") + FIG1[5:]
    confirmer = Confirmer(config, task, "auto", lambda text: None)
    try:
        edits = ranked_edits(confirmer, FIG1, checker, task.pools[config.pool].vocabulary, set())
    finally:
        confirmer.close()
    assert swapped in edits
    result = confirm_in_detail(config, task, [FIG1], checker)
    assert result.holds and result.repaired and result.chosen.tree == swapped


def test_a_round_where_no_try_comes_closer_goes_on_until_its_budget_is_spent() -> None:
    config, task, checker = confirming(confirm_in="test_confirm:Hopeless", confirm_in_repair_episodes=120)
    result = confirm_in_detail(config, task, [FIG1], checker)
    repairs = result.tried[1:]
    # more tries than a round's 20, each given up after its first chunk
    assert len(repairs) == 120 // CHUNK > 20


def test_edits_that_behave_alike_are_tried_once() -> None:
    config, task, checker = confirming()
    confirmer = Confirmer(config, task, "auto", lambda text: None)
    try:
        edits = ranked_edits(confirmer, FIG1, checker, task.pools[config.pool].vocabulary, set())
    finally:
        confirmer.close()
    assert edits and FIG1 not in edits and len(set(edits)) == len(edits)
    # inserting a second ``tuck`` next to each ``tuck`` does the same as the tree itself:
    # those copies come out alike on every screening episode, so at most one of them is left
    tuck = FIG1.index("tuck")
    doubled = [FIG1[:tuck] + ("tuck",) + FIG1[tuck:], FIG1[: tuck + 1] + ("tuck",) + FIG1[tuck + 1 :]]
    assert sum(edit in doubled for edit in edits) <= 1


def test_a_run_reports_the_tree_that_holds_and_final_json_records_both_simulators(tmp_path: Path) -> None:
    values = {"faults": "deterministic", "generations": 40, "seed": 4, "confirm_in": "test_confirm:Sweeping",
              "confirm_in_episodes": 4, "workers": 1}
    learn(make_config(values), tmp_path / "run", quiet=True)
    final = json.loads((tmp_path / "run" / "final.json").read_text())
    best = json.loads((tmp_path / "run" / "best.json").read_text())
    assert final["confirmed_in"]["task"] == "test_confirm:Sweeping" and final["confirmed_in"]["holds"]
    assert final["confirmed_in"]["holds_clearly"]
    assert set(final["confirmed_in"]["levels"]) == {"deterministic"}
    level = final["confirmed_in"]["levels"]["deterministic"]
    assert level["detailed"]["episodes"] == 4 and level["state_machine"]["success_rate"] == 1.0
    assert best["text"].split().count("localise") <= 1 and best["final_choice"]["confirmed_in"]["holds"]


def test_levels_are_the_run_s_and_none_where_nothing_fails() -> None:
    config, task, _ = confirming()
    assert levels_checked(config, task, Sweeping()) == ("deterministic", "stoch3")
    config, task, _ = confirming(faults="deterministic")
    assert levels_checked(config, task, Sweeping()) == ("deterministic",)


def test_a_detailed_task_that_cannot_play_the_run_s_trees_is_one_line(tmp_path: Path) -> None:
    code, err = run_cli("learn", "--confirm", "bricks", "--out", str(tmp_path / "x"), "--quiet")
    assert code == 2 and "task 'bricks' cannot play the leaves" in err and len(err.splitlines()) == 1
    with pytest.raises(EvobtError, match="confirm_in_slack=1.5 is outside"):
        make_config({"confirm_in": "mujoco", "confirm_in_slack": 1.5})


def test_of_candidates_that_behave_alike_only_the_first_is_played() -> None:
    config, task, checker = confirming()
    confirmer = Confirmer(config, task, "auto", lambda text: None)
    try:
        options = [option for option in neighbours(FIG1, task.pools[config.pool].leaves) if checker.is_valid(option)]
        groups: dict[object, list[tuple[str, ...]]] = {}
        for one in screen(confirmer, [FIG1, *options]):
            groups.setdefault(one.behaviour, []).append(one.tree)
        first, second = next(trees for trees in groups.values() if len(trees) > 1 and FIG1 not in trees)[:2]
        assert distinct(confirmer, [FIG1, first, second, FIG1]) == [FIG1, first]
    finally:
        confirmer.close()


UNTIDY = tuple(FIG1_TEXT.replace(" pick ", " f( pick ) ").split())
"""Fig. 1 with a one-child Fallback around ``pick``: what only the tidy step takes away."""
RELOCALISING_TEXT = ("f( task_done? s( f( have_block? s( localise tuck up move_pick0 down pick ) ) up localise "
                     "move_place down place ) )")
RELOCALISING = tuple(RELOCALISING_TEXT.split())
"""A tidy tree at stoch3 (its second ``localise`` pays there) that fails in Sweeping."""


def test_a_runner_up_is_played_and_reported_as_the_run_s_tidying_gives_it(tmp_path: Path) -> None:
    from evobt.learn.session import LearningSession, RunFolder

    config, task, checker = confirming(tidy_episodes=2000)
    session = LearningSession(config, RunFolder(tmp_path / "run"), quiet=True)
    tidied = session._tidying(checker, lambda text: None)
    assert tidied(UNTIDY) == FIG1 and tidied(RELOCALISING) == RELOCALISING
    result = confirm_in_detail(config, task, [RELOCALISING, UNTIDY], checker, tidied=tidied)
    assert result.holds and result.chosen.tree == FIG1
    assert [checked.tree for checked in result.tried] == [RELOCALISING, FIG1]
    untidied = confirm_in_detail(config, task, [RELOCALISING, UNTIDY], checker)
    assert untidied.chosen.tree == UNTIDY


def test_a_run_that_does_not_tidy_plays_its_runners_up_as_they_are(tmp_path: Path) -> None:
    from evobt.learn.session import LearningSession, RunFolder

    config, _, checker = confirming(tidy_episodes=0)
    session = LearningSession(config, RunFolder(tmp_path / "run"), quiet=True)
    assert session._tidying(checker, lambda text: None)(UNTIDY) == UNTIDY
