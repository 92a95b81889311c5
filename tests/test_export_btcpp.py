"""BehaviorTree.CPP XML export and import: the identity, the ID mapping, the node model."""

from __future__ import annotations

import random
import xml.etree.ElementTree as ElementTree

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from evobt.errors import EvobtError
from evobt.export.btcpp import MAX_CONTROL_DEPTH, NodeIds, node_id, to_btcpp_xml
from evobt.export.btcpp_import import from_btcpp_xml
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Vocabulary
from evobt.interop.agreement import REFERENCE_SOLUTIONS, random_trees
from evobt.tasks.pickplace.behaviors import VOCABULARY

FIG1 = tuple(REFERENCE_SOLUTIONS[0][0].split())


def well_formed_trees(max_leaves: int = 30) -> st.SearchStrategy[tuple[str, ...]]:
    """Any well-formed tree over the whole vocabulary, GP rules or not."""
    leaves = st.sampled_from(VOCABULARY.leaves)

    def extend(children: st.SearchStrategy) -> st.SearchStrategy:
        return st.tuples(st.sampled_from((SEQUENCE, FALLBACK)), st.lists(children, min_size=1, max_size=6)).map(
            lambda pair: (pair[0], *(token for child in pair[1] for token in child), UP)
        )

    return st.recursive(leaves.map(lambda leaf: (leaf,)), extend, max_leaves=max_leaves)


@settings(max_examples=400, deadline=None)
@given(well_formed_trees())
def test_export_then_import_is_the_identity(tree: tuple[str, ...]) -> None:
    assert from_btcpp_xml(to_btcpp_xml(tree)) == tree


def test_export_then_import_is_the_identity_on_thousands_of_random_trees() -> None:
    trees = random_trees(3000, seed=11)
    assert len(set(trees)) > 2800
    for tree in trees:
        assert from_btcpp_xml(to_btcpp_xml(tree)) == tree


def test_the_fig1_tree_is_written_as_reactive_nodes_with_camel_case_ids() -> None:
    root = ElementTree.fromstring(to_btcpp_xml(FIG1))
    assert root.get("BTCPP_format") == "4"
    assert root.get("main_tree_to_execute") == "MainTree"
    (tree,) = root.findall("BehaviorTree")
    assert tree.get("ID") == "MainTree"
    top = tree[0]
    assert top.tag == "ReactiveFallback"
    assert [child.tag for child in top] == ["TaskDone", "ReactiveSequence"]
    assert top[0].get("name") == "task_done?"
    assert [child.tag for child in top[1]][:3] == ["Localise", "Up", "ReactiveFallback"]


def test_the_node_model_declares_every_action_and_condition_once() -> None:
    model = ElementTree.fromstring(to_btcpp_xml(FIG1)).find("TreeNodesModel")
    assert model is not None
    actions = [entry.get("ID") for entry in model.findall("Action")]
    conditions = [entry.get("ID") for entry in model.findall("Condition")]
    assert actions == [node_id(token) for token in VOCABULARY.actions]
    assert conditions == [node_id(token) for token in VOCABULARY.conditions]
    assert len(set(actions + conditions)) == len(VOCABULARY.leaves)


@pytest.mark.parametrize(
    ("token", "identifier"),
    [("have_block?", "HaveBlock"), ("not_have_block?", "NotHaveBlock"), ("move_pick0", "MovePick0"),
     ("move_rand_9", "MoveRand9"), ("cube2_placed?", "Cube2Placed"), ("localise", "Localise")],
)  # fmt: skip
def test_node_ids_are_camel_case_and_map_back(token: str, identifier: str) -> None:
    assert node_id(token) == identifier
    assert NodeIds.of(VOCABULARY).token_of[identifier] == token


def test_a_vocabulary_whose_ids_would_collide_is_refused() -> None:
    with pytest.raises(EvobtError, match="share the ID 'GoHome'"):
        to_btcpp_xml(("go_home",), Vocabulary((), ("go_home", "goHome")))


def test_a_leaf_named_like_a_builtin_node_is_refused() -> None:
    with pytest.raises(EvobtError, match="BehaviorTree.CPP's own node 'Sequence'"):
        to_btcpp_xml(("sequence",), Vocabulary((), ("sequence",)))


def test_a_lone_leaf_and_a_custom_tree_id_round_trip() -> None:
    xml = to_btcpp_xml(("tuck",), tree_id="Learned_7")
    assert '<BehaviorTree ID="Learned_7">' in xml
    assert from_btcpp_xml(xml) == ("tuck",)
    with pytest.raises(EvobtError, match="tree ID"):
        to_btcpp_xml(("tuck",), tree_id="7 bad")


def test_explicit_leaves_extra_attributes_and_renamed_nodes_are_read() -> None:
    xml = """<root BTCPP_format="4">
      <BehaviorTree ID="T" _fullpath="">
        <ReactiveSequence name="anything" _uid="3">
          <Condition ID="HaveBlock" name="renamed in Groot2"/>
          <Action ID="MovePlace"/>
          <!-- a comment -->
          <Place/>
        </ReactiveSequence>
      </BehaviorTree>
    </root>"""
    assert from_btcpp_xml(xml) == ("s(", "have_block?", "move_place", "place", ")")


def test_the_main_tree_or_the_named_tree_is_read_from_several() -> None:
    xml = """<root BTCPP_format="4" main_tree_to_execute="B">
      <BehaviorTree ID="A"><Tuck/></BehaviorTree>
      <BehaviorTree ID="B"><Pick/></BehaviorTree>
    </root>"""
    assert from_btcpp_xml(xml) == ("pick",)
    assert from_btcpp_xml(xml, tree_id="A") == ("tuck",)


def test_trees_as_deep_as_the_limit_round_trip_and_deeper_ones_are_refused() -> None:
    rng = random.Random(3)
    kinds = [SEQUENCE if depth % 2 == 0 else FALLBACK for depth in range(MAX_CONTROL_DEPTH)]
    deep = (*kinds, rng.choice(VOCABULARY.actions), *[UP] * MAX_CONTROL_DEPTH)
    assert from_btcpp_xml(to_btcpp_xml(deep)) == deep
    with pytest.raises(EvobtError, match="deeper than"):
        to_btcpp_xml((SEQUENCE, *deep, UP))
