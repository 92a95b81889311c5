"""Tick semantics: reactive Sequence and Fallback, halting, leaves, the episode loop."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evobt.engine import EpisodeLimits, Fallback, Leaf, Sequence, Status, build_tree, run_episode
from evobt.engine.nodes import ControlNode

S, F, R, INVALID = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID


class Scripted:
    """A behavior that returns the given statuses in turn (the last one forever)."""

    def __init__(self, *script: Status) -> None:
        self.script = list(script)
        self.updates = 0
        self.initialisations = 0

    def initialise(self) -> None:
        self.initialisations += 1

    def update(self) -> Status:
        status = self.script[min(self.updates, len(self.script) - 1)]
        self.updates += 1
        return status


class Spy:
    """A node with a settable status that counts how often it is ticked and halted."""

    def __init__(self, status: Status = INVALID, returns: Status = S) -> None:
        self.status = status
        self.returns = returns
        self.ticks = 0
        self.halts = 0

    def tick(self) -> Status:
        self.ticks += 1
        self.status = self.returns
        return self.status

    def halt(self) -> None:
        self.halts += 1
        self.status = INVALID


def leaf(*script: Status) -> Leaf:
    return Leaf(Scripted(*script))


def updates(node: Leaf) -> int:
    return node.behavior.updates


# ----- return rules -----


def test_sequence_succeeds_when_every_child_succeeds() -> None:
    children = [leaf(S), leaf(S), leaf(S)]
    assert Sequence(children).tick() == S
    assert [updates(c) for c in children] == [1, 1, 1]


@pytest.mark.parametrize("decisive", [F, R])
def test_sequence_returns_at_the_first_failing_or_running_child(decisive: Status) -> None:
    children = [leaf(S), leaf(decisive), leaf(S)]
    node = Sequence(children)
    assert node.tick() == decisive
    assert node.status == decisive
    assert [updates(c) for c in children] == [1, 1, 0]


def test_fallback_fails_when_every_child_fails() -> None:
    children = [leaf(F), leaf(F)]
    assert Fallback(children).tick() == F
    assert [updates(c) for c in children] == [1, 1]


@pytest.mark.parametrize("decisive", [S, R])
def test_fallback_returns_at_the_first_succeeding_or_running_child(decisive: Status) -> None:
    children = [leaf(F), leaf(decisive), leaf(F)]
    assert Fallback(children).tick() == decisive
    assert [updates(c) for c in children] == [1, 1, 0]


def test_control_nodes_restart_from_the_first_child_every_tick() -> None:
    first, second = leaf(S), leaf(R)
    node = Sequence([first, second])
    for _ in range(3):
        assert node.tick() == R
    assert updates(first) == 3 and updates(second) == 3


def test_a_control_node_needs_children() -> None:
    with pytest.raises(ValueError):
        Sequence([])


# ----- leaves -----


def test_leaf_initialises_only_when_not_running() -> None:
    node = leaf(R, R, S, F)
    for expected in (R, R, S, F):
        assert node.tick() == expected
        assert node.status == expected
    # before tick 1 (INVALID) and tick 4 (after SUCCESS), not while RUNNING
    assert node.behavior.initialisations == 2


def test_halted_leaf_is_invalid_but_keeps_its_behavior_memory() -> None:
    behavior = Scripted(R, S)
    node = Leaf(behavior)
    assert node.tick() == R
    node.halt()
    assert node.status == INVALID
    assert behavior.updates == 1
    # the behavior continues where it was: its script is not rewound
    assert node.tick() == S
    assert behavior.initialisations == 2


# ----- halting -----


def test_later_running_sibling_is_halted_when_the_deciding_child_changes() -> None:
    condition = leaf(F, S)
    action = leaf(R)
    node = Fallback([condition, action])
    assert node.tick() == R
    assert node.previous is action and action.status == R
    assert node.tick() == S
    assert node.previous is condition
    assert action.status == INVALID


def test_first_decision_halts_later_siblings() -> None:
    later = Spy(status=S)
    node = Sequence([leaf(R), later])
    node.tick()
    assert later.halts == 1 and later.ticks == 0


def test_same_deciding_child_halts_nothing() -> None:
    later = Spy(status=S)
    node = Sequence([leaf(R), later])
    node.tick()
    later.status = S
    node.tick()
    assert later.halts == 1
    assert later.status == S


def test_halting_skips_invalid_siblings() -> None:
    invalid, ticked = Spy(status=INVALID), Spy(status=F)
    node = Fallback([leaf(S), invalid, ticked])
    assert node.tick() == S
    assert invalid.halts == 0
    assert ticked.halts == 1


def test_only_siblings_after_the_deciding_child_are_halted() -> None:
    before = Spy(status=S, returns=S)
    node = Sequence([before, leaf(F)])
    node.tick()
    assert before.halts == 0 and before.status == S


def test_halted_control_node_forgets_its_previous_child_and_halts_all_children() -> None:
    first, later, never = Spy(returns=R), Spy(status=S), Spy(status=INVALID)
    node = Sequence([first, later, never])
    node.tick()
    assert node.previous is first and later.halts == 1
    later.status = S
    node.halt()
    assert node.previous is None
    assert node.status == INVALID
    assert (first.halts, later.halts, never.halts) == (1, 2, 1)
    assert first.status == INVALID
    # with no previous child, the same deciding child halts its later siblings again
    later.status = S
    node.tick()
    assert later.halts == 3


def test_halting_a_control_node_reaches_nested_leaves_without_resetting_behaviors() -> None:
    inner_action = leaf(R, S)
    inner = Fallback([leaf(F), inner_action])
    root = Sequence([leaf(S), inner])
    assert root.tick() == R
    inner.halt()
    assert inner_action.status == INVALID and inner.status == INVALID
    assert root.tick() == S
    assert updates(inner_action) == 2


def test_exhausted_control_node_records_its_last_child() -> None:
    children = [leaf(S), leaf(S)]
    sequence = Sequence(children)
    assert sequence.tick() == S
    assert sequence.previous is children[-1]
    fallback_children = [leaf(F), leaf(F), leaf(F)]
    fallback = Fallback(fallback_children)
    assert fallback.tick() == F
    assert fallback.previous is fallback_children[-1]


def test_exhaustion_halts_nothing() -> None:
    spies = [Spy(status=S, returns=S), Spy(status=S, returns=S)]
    Sequence(spies).tick()
    assert [s.halts for s in spies] == [0, 0]


def test_the_two_kinds_differ_only_in_their_deciding_status() -> None:
    assert issubclass(Sequence, ControlNode) and issubclass(Fallback, ControlNode)
    assert (Sequence.decisive, Sequence.exhausted) == (F, S)
    assert (Fallback.decisive, Fallback.exhausted) == (S, F)


# ----- building -----


def test_build_tree_mirrors_the_tokens_and_gives_each_leaf_its_own_behavior() -> None:
    made: list[str] = []

    def make(token: str) -> Scripted:
        made.append(token)
        return Scripted(S)

    root = build_tree(("f(", "a?", "s(", "b", "b", ")", ")"), make)
    assert isinstance(root, Fallback)
    assert made == ["a?", "b", "b"]
    inner = root.children[1]
    assert isinstance(inner, Sequence)
    assert inner.children[0].behavior is not inner.children[1].behavior


def test_build_tree_of_a_lone_leaf() -> None:
    root = build_tree(("pick",), lambda token: Scripted(F))
    assert isinstance(root, Leaf)
    assert root.tick() == F


def test_build_tree_refuses_unbalanced_tokens() -> None:
    with pytest.raises(ValueError):
        build_tree(("s(", "b"), lambda token: Scripted(S))


def test_deeply_nested_trees_can_be_ticked() -> None:
    depth = 3000
    tokens = ("s(", "f(") * depth + ("b",) + (")",) * (2 * depth)
    root = build_tree(tokens, lambda token: Scripted(R, S))
    assert root.tick() == R
    root.halt()
    assert root.tick() == S


# ----- the episode loop -----


def test_default_limits_are_the_papers() -> None:
    assert EpisodeLimits() == EpisodeLimits(max_ticks=60, max_failures=5, successes_in_a_row=2)


def test_a_running_root_stops_after_60_ticks() -> None:
    root = leaf(R)
    assert run_episode(root) == 60
    assert updates(root) == 60


def test_a_failing_root_is_ticked_again_until_it_has_failed_5_times() -> None:
    assert run_episode(leaf(F)) == 5


def test_failures_count_in_total_not_in_a_row() -> None:
    root = leaf(F, R, F, S, F, R, F, R, F, R)
    assert run_episode(root) == 9


def test_two_consecutive_successes_end_the_episode() -> None:
    assert run_episode(leaf(S)) == 2
    assert run_episode(leaf(S, F, S, S)) == 4


def test_successes_must_be_consecutive() -> None:
    alternating = Scripted(*[S, R] * 40)
    assert run_episode(Leaf(alternating)) == 60


def test_the_limits_can_be_changed() -> None:
    limits = EpisodeLimits(max_ticks=7, max_failures=2, successes_in_a_row=3)
    assert run_episode(leaf(R), limits) == 7
    assert run_episode(leaf(F), limits) == 2
    assert run_episode(leaf(S), limits) == 3


# ----- properties -----

STATUS_SCRIPTS = st.lists(st.sampled_from([S, F, R]), min_size=1, max_size=6)


def _random_tree(draw: st.DrawFn, depth: int = 0) -> Leaf | ControlNode:
    if depth >= 3 or draw(st.booleans()):
        return Leaf(Scripted(*draw(STATUS_SCRIPTS)))
    kind = draw(st.sampled_from([Sequence, Fallback]))
    return kind([_random_tree(draw, depth + 1) for _ in range(draw(st.integers(1, 4)))])


random_trees = st.composite(_random_tree)


def _control_nodes(node: Leaf | ControlNode) -> list[ControlNode]:
    if isinstance(node, Leaf):
        return []
    found = [node]
    for child in node.children:
        found.extend(_control_nodes(child))
    return found


@settings(max_examples=200)
@given(random_trees(), st.integers(1, 8))
def test_after_every_tick_nothing_after_the_deciding_child_is_left_active(root, ticks: int) -> None:
    for _ in range(ticks):
        root.tick()
        for node in _control_nodes(root):
            if node.status == INVALID or node.previous is None:
                continue
            position = next(i for i, child in enumerate(node.children) if child is node.previous)
            assert all(child.status == INVALID for child in node.children[position + 1 :])
