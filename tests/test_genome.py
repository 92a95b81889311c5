"""Genome: the two tree forms, the well-formed check, the structural rules and spans."""

from __future__ import annotations

import contextlib
import json
import re

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evobt.errors import TreeError
from evobt.genome import (
    CONTROL_TOKENS,
    FALLBACK,
    SEQUENCE,
    UP,
    Vocabulary,
    check_well_formed,
    child_starts,
    is_condition_name,
    is_valid,
    parent_of,
    read_tree,
    rule_violations,
    subtree_end,
    tokens_from_json,
    tokens_from_text,
    tree_length,
    tree_to_json,
    tree_to_text,
)
from evobt.tasks.pickplace.behaviors import VOCABULARY
from evobt.tasks.pickplace.pools import pool, pools

FIG1 = "f( task_done? s( localise up f( have_block? s( tuck move_pick0 ) ) down pick move_place place ) )"


def violations(text: str, leaves: tuple[str, ...] | None = None) -> list[str]:
    return rule_violations(read_tree(text, VOCABULARY), VOCABULARY, leaves)


def well_formed_error(tree: str | list[str]) -> str:
    tokens = tuple(tree.split()) if isinstance(tree, str) else tuple(tree)
    with pytest.raises(TreeError) as caught:
        check_well_formed(tokens, VOCABULARY)
    return str(caught.value)


# ----- forms -----


def test_text_form_reads_tokens_in_prefix_order() -> None:
    tree = read_tree(FIG1, VOCABULARY)
    assert tree[:4] == ("f(", "task_done?", "s(", "localise")
    assert tree[-2:] == (UP, UP)
    assert len(tree) == 18


def test_text_form_accepts_any_white_space() -> None:
    assert read_tree("  f(\tlocalise\n  pick )\n", VOCABULARY) == ("f(", "localise", "pick", ")")
    assert tokens_from_text("a  b\tc") == ("a", "b", "c")


def test_json_form_reads_the_same_tokens_as_the_text_form() -> None:
    text_tree = read_tree(FIG1, VOCABULARY)
    assert read_tree(json.dumps(FIG1.split()), VOCABULARY) == text_tree
    assert read_tree("  " + tree_to_json(text_tree), VOCABULARY) == text_tree


def test_printing_gives_both_forms() -> None:
    tree = read_tree(FIG1, VOCABULARY)
    assert tree_to_text(tree) == FIG1
    assert json.loads(tree_to_json(tree)) == FIG1.split()


def test_a_lone_leaf_is_a_tree() -> None:
    assert read_tree("localise", VOCABULARY) == ("localise",)
    assert read_tree('["task_done?"]', VOCABULARY) == ("task_done?",)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[1, 2", "not valid JSON"),
        ('{"tree": 1}', "is not in the vocabulary"),
        ('"f("', "is not in the vocabulary"),
        ('["f(", 3, ")"]', "token 1 3 is not a string"),
        ('[["f("]]', "token 0 ['f('] is not a string"),
        ("[" * 100_000, "not valid JSON"),
        ("[" + "7" * 5000 + "]", "not valid JSON"),
    ],
)
def test_bad_json_is_a_tree_error(text: str, message: str) -> None:
    with pytest.raises(TreeError, match=re.escape(message)):
        read_tree(text, VOCABULARY)


def test_json_that_is_not_a_list_is_refused() -> None:
    with pytest.raises(TreeError, match="must be a list"):
        tokens_from_json('{"a": 1}')


def test_too_many_tokens_are_refused_before_checking() -> None:
    with pytest.raises(TreeError, match="at most 100000"):
        read_tree("localise " * 100_001, VOCABULARY)


# ----- well-formed -----


def test_empty_tree() -> None:
    assert well_formed_error("   ") == "the tree is empty"
    with pytest.raises(TreeError, match="empty"):
        read_tree("[]", VOCABULARY)


def test_unknown_token_names_its_position_and_a_near_miss() -> None:
    message = well_formed_error("f( task_done? s( localize pick ) )")
    assert message == "token 3 'localize' is not in the vocabulary; did you mean 'localise'?"


def test_unknown_token_without_a_near_miss() -> None:
    assert well_formed_error("f( xyzzy )") == "token 1 'xyzzy' is not in the vocabulary"


def test_non_string_token() -> None:
    assert well_formed_error(["f(", None, ")"]) == "token 1 None is not a string"


def test_leaf_followed_by_tokens() -> None:
    message = well_formed_error("localise pick")
    assert message.startswith("token 0 'localise' is a leaf followed by more tokens")


def test_lone_control_node_or_bracket() -> None:
    assert well_formed_error("s(").startswith("token 0 's(' alone is not a tree")
    assert well_formed_error(")").startswith("token 0 ')' alone is not a tree")


def test_leading_bracket_closes_nothing() -> None:
    assert well_formed_error(") f( pick )") == "token 0 ')' closes nothing"


def test_unbalanced_tree_names_the_open_node() -> None:
    assert well_formed_error("f( pick s( place )") == "'f(' at 0 is never closed"
    assert well_formed_error("f( pick s( place") == "'s(' at 2 is never closed"


def test_childless_control_node() -> None:
    assert well_formed_error("f( pick s( ) )") == "token 3 ')' closes 's(' at 2, which has no children"


def test_closing_the_root_early() -> None:
    assert well_formed_error("f( pick ) place )") == "token 2 ')' closes the root but tokens follow it"
    assert well_formed_error("f( pick ) s( place )") == "token 2 ')' closes the root but tokens follow it"


def test_well_formed_trees_pass() -> None:
    for text in (FIG1, "f( move_pick1 )", "s( f( s( pick ) ) )", "tuck"):
        check_well_formed(tuple(text.split()), VOCABULARY)


# ----- structural rules -----


def test_reference_trees_break_no_rule() -> None:
    assert violations(FIG1) == []
    assert violations(FIG1, pool("scenario1").leaves) == []
    assert is_valid(read_tree(FIG1, VOCABULARY), VOCABULARY)


def test_single_child_control_node_is_allowed() -> None:
    assert violations("s( up f( move_pick1 ) )") == []


def test_sequence_under_sequence() -> None:
    assert violations("f( s( pick s( place ) ) )") == ["token 3 's(' is a Sequence directly under the Sequence at 1"]


def test_fallback_under_fallback() -> None:
    assert violations("f( pick f( place ) )") == ["token 2 'f(' is a Fallback directly under the Fallback at 0"]


def test_alternating_control_nodes_are_allowed() -> None:
    assert violations("s( f( s( f( pick ) ) ) )") == []


def test_condition_as_last_child() -> None:
    text = "f( task_done? up s( localise up tuck have_block? ) )"
    assert violations(text) == ["token 7 'have_block?' is the last child of 's(' at 3"]


def test_condition_as_only_child_is_its_last_child() -> None:
    assert violations("s( pick f( have_block? ) )") == ["token 3 'have_block?' is the last child of 'f(' at 2"]


def test_lone_condition_has_no_parent() -> None:
    assert violations("task_done?") == []


def test_identical_adjacent_conditions() -> None:
    expected = ["token 1 'have_block?' is followed by the same condition"]
    assert violations("f( have_block? have_block? pick )") == expected


def test_identical_adjacent_actions_and_separated_conditions_are_allowed() -> None:
    assert violations("s( tuck tuck )") == []
    assert violations("f( have_block? s( have_block? pick ) pick )") == []


def test_several_violations_are_all_reported_in_order() -> None:
    problems = violations("s( s( pick ) task_done? task_done? )")
    assert problems == [
        "token 1 's(' is a Sequence directly under the Sequence at 0",
        "token 4 'task_done?' is followed by the same condition",
        "token 5 'task_done?' is the last child of 's(' at 0",
    ]


def test_pool_membership() -> None:
    leaves = pool("scenario1").leaves
    assert violations("f( localise move_pick1 )", leaves) == ["token 2 'move_pick1' is not in the pool of this run"]
    assert violations("f( localise move_pick1 )") == []
    assert not is_valid(read_tree("f( localise move_pick1 )", VOCABULARY), VOCABULARY, leaves)


def test_is_valid_is_false_for_malformed_trees() -> None:
    assert not is_valid(("f(",), VOCABULARY)
    assert not is_valid(("f(", "nothing", ")"), VOCABULARY)


def test_every_pool_is_drawn_from_the_vocabulary() -> None:
    for each in pools().values():
        assert set(each.leaves) <= set(VOCABULARY.leaves), each.name
    assert len(pool("scenario1").leaves) == 11
    assert len(pool("scenario1-low-noise").leaves) == 11 + 7
    assert len(pool("scenario1-high-noise").leaves) == 11 + 21


# ----- tokens and vocabulary -----


def test_length_counts_every_token_but_up() -> None:
    assert tree_length(read_tree(FIG1, VOCABULARY)) == 14
    assert tree_length(("pick",)) == 1


def test_conditions_end_with_a_question_mark() -> None:
    assert is_condition_name("have_block?")
    assert not is_condition_name("pick")
    assert all(VOCABULARY.is_condition(c) and not VOCABULARY.is_action(c) for c in VOCABULARY.conditions)
    assert all(VOCABULARY.is_action(a) for a in VOCABULARY.actions)


@pytest.mark.parametrize(
    ("conditions", "actions"),
    [(("ok",), ()), ((), ("bad?",)), ((), ("two words",)), ((), ("s(",)), ((), ("a", "a")), ((), ("",))],
)
def test_vocabulary_refuses_bad_leaf_names(conditions: tuple[str, ...], actions: tuple[str, ...]) -> None:
    with pytest.raises(ValueError):
        Vocabulary(conditions, actions)


def test_restricted_vocabulary_keeps_order_and_control_tokens() -> None:
    small = VOCABULARY.restricted(["pick", "have_block?", "localise"])
    assert small.conditions == ("have_block?",)
    assert small.actions == ("localise", "pick")
    assert small.knows(SEQUENCE) and small.knows(UP) and not small.knows("place")


# ----- spans -----


def test_spans_of_the_fig1_tree() -> None:
    tree = read_tree(FIG1, VOCABULARY)
    assert subtree_end(tree, 0) == len(tree)
    assert subtree_end(tree, 1) == 2
    assert child_starts(tree, 0) == [1, 2]
    assert child_starts(tree, 2) == [3, 4, 5, 12, 13, 14, 15]
    assert child_starts(tree, 5) == [6, 7]
    assert tree[subtree_end(tree, 5) - 1] == UP and subtree_end(tree, 5) == 12
    assert parent_of(tree, 0) is None
    assert parent_of(tree, 2) == 0
    assert parent_of(tree, 12) == 2
    assert parent_of(tree, 9) == 7


def test_subtree_end_of_an_unbalanced_tree() -> None:
    with pytest.raises(ValueError):
        subtree_end(("s(", "pick"), 0)


# ----- properties -----

LEAVES = st.sampled_from(VOCABULARY.leaves)


def _node(kind: str, children: list[tuple[str, ...]]) -> tuple[str, ...]:
    return (kind, *(token for child in children for token in child), UP)


TREES = st.recursive(
    LEAVES.map(lambda leaf: (leaf,)),
    lambda children: st.builds(_node, st.sampled_from(CONTROL_TOKENS), st.lists(children, min_size=1, max_size=5)),
    max_leaves=40,
)


@given(TREES)
def test_random_trees_print_and_reparse_identically(tree: tuple[str, ...]) -> None:
    text = tree_to_text(tree)
    assert read_tree(text, VOCABULARY) == tree
    assert read_tree(tree_to_json(tree), VOCABULARY) == tree
    assert tree_to_text(read_tree(text, VOCABULARY)) == text


@given(TREES)
def test_spans_partition_random_trees(tree: tuple[str, ...]) -> None:
    assert subtree_end(tree, 0) == len(tree)
    for index, token in enumerate(tree):
        if token in CONTROL_TOKENS:
            starts = child_starts(tree, index)
            assert starts
            for start in starts:
                assert parent_of(tree, start) == index
            assert subtree_end(tree, starts[-1]) == subtree_end(tree, index) - 1


SOUP_TOKENS = st.sampled_from(
    [*VOCABULARY.leaves[:6], SEQUENCE, FALLBACK, UP, UP, "[", "]", '"', "pick?", "S(", "f(x", "", " "]
)


@settings(max_examples=300)
@given(st.lists(SOUP_TOKENS, max_size=30))
def test_token_soup_parses_or_raises_tree_error(soup: list[str]) -> None:
    for text in (" ".join(soup), json.dumps(soup)):
        try:
            tree = read_tree(text, VOCABULARY)
        except TreeError:
            continue
        assert tree_to_text(tree).split() == list(tree)
        rule_violations(tree, VOCABULARY)


@settings(max_examples=300)
@given(st.text())
def test_random_text_never_raises_anything_but_tree_error(text: str) -> None:
    for candidate in (text, "[" + text, '["' + text + '"]'):
        with contextlib.suppress(TreeError):
            read_tree(candidate, VOCABULARY)


@given(st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(), st.lists, max_leaves=10))
def test_random_json_values_never_raise_anything_but_tree_error(value: object) -> None:
    with contextlib.suppress(TreeError):
        read_tree(json.dumps([value]), VOCABULARY)


def test_fold_tree_builds_bottom_up_in_token_order() -> None:
    from evobt.genome.spans import fold_tree

    calls: list[str] = []

    def leaf(token: str) -> str:
        calls.append(token)
        return token

    def control(kind: str, children: list[str]) -> str:
        calls.append(kind)
        return f"{kind}{' '.join(children)} )"

    tree = ("f(", "task_done?", "s(", "localise", "pick", ")", "place", ")")
    assert fold_tree(tree, leaf, control) == "f(task_done? s(localise pick ) place )"
    assert calls == ["task_done?", "localise", "pick", "s(", "place", "f("]
    assert fold_tree(("pick",), leaf, control) == "pick"
    with pytest.raises(ValueError):
        fold_tree(("pick", "place"), leaf, control)
