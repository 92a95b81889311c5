"""Writing trees as BehaviorTree.CPP v4 XML, and the token <-> node ID mapping.

``s(`` and ``f(`` become ``ReactiveSequence`` and ``ReactiveFallback`` (no memory, like
the reference). A leaf becomes a node whose ID is its token in CamelCase
(``have_block?`` -> ``HaveBlock``, ``move_pick0`` -> ``MovePick0``): tokens such as
``have_block?`` are not valid XML element names, and BT.CPP IDs are CamelCase by
convention. The token itself is kept in the node's ``name`` attribute, so Groot2 shows
it; the ID alone decides the token on import, through :class:`NodeIds`, which refuses a
vocabulary whose IDs would collide. The ``TreeNodesModel`` declares every action and
condition of the vocabulary, so Groot2 opens the file and offers the whole palette.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cache
from xml.sax.saxutils import quoteattr

from evobt.errors import EvobtError
from evobt.genome.rules import check_well_formed
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Vocabulary
from evobt.tasks.pickplace.behaviors import VOCABULARY

REACTIVE_SEQUENCE = "ReactiveSequence"
REACTIVE_FALLBACK = "ReactiveFallback"
DEFAULT_TREE_ID = "MainTree"
# tinyxml2, BT.CPP's parser, stops at 500 nested elements; root and BehaviorTree take two.
MAX_CONTROL_DEPTH = 256

_ID_PATTERN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
# Node IDs BT.CPP v4 registers itself: a leaf must never be mistaken for one of them.
BUILTIN_IDS = frozenset(
    {
        "AlwaysFailure", "AlwaysSuccess", "Delay", "Fallback", "ForceFailure", "ForceSuccess",
        "IfThenElse", "Inverter", "KeepRunningUntilFailure", "LoopBool", "LoopDouble", "LoopInt",
        "LoopString", "Parallel", "ParallelAll", "Precondition", "ReactiveFallback",
        "ReactiveSequence", "Repeat", "RetryUntilSuccessful", "RunOnce", "Script",
        "ScriptCondition", "Sequence", "SequenceWithMemory", "SetBlackboard", "Sleep", "SubTree",
        "Switch2", "Switch3", "Switch4", "Switch5", "Switch6", "Timeout", "WasEntryUpdated",
        "WhileDoElse", "SkipUnlessUpdated", "UnsetBlackboard", "EntryUpdated", "TestNode",
        "Action", "Condition", "Control", "Decorator", "BehaviorTree", "TreeNodesModel", "root",
    }
)  # fmt: skip


def node_id(token: str) -> str:
    """The BT.CPP ID of a leaf token: CamelCase words, without the trailing ``?``."""
    words = token.removesuffix("?").replace("-", "_").split("_")
    return "".join(word[:1].upper() + word[1:] for word in words if word)


@dataclass(frozen=True)
class NodeIds:
    """The two-way mapping between a vocabulary's leaf tokens and BT.CPP node IDs."""

    vocabulary: Vocabulary
    token_of: dict[str, str]

    @classmethod
    def of(cls, vocabulary: Vocabulary) -> NodeIds:
        return _node_ids(vocabulary)

    def id_of(self, token: str) -> str:
        return node_id(token)

    def is_condition_id(self, identifier: str) -> bool:
        return self.vocabulary.is_condition(self.token_of[identifier])


@cache
def _node_ids(vocabulary: Vocabulary) -> NodeIds:
    token_of: dict[str, str] = {}
    for token in vocabulary.leaves:
        identifier = node_id(token)
        if not _ID_PATTERN.match(identifier):
            raise EvobtError(f"leaf {token!r} has no BehaviorTree.CPP ID (it would be {identifier!r})")
        if identifier in BUILTIN_IDS:
            raise EvobtError(f"leaf {token!r} would take the ID of BehaviorTree.CPP's own node {identifier!r}")
        if identifier in token_of:
            raise EvobtError(f"leaves {token_of[identifier]!r} and {token!r} would share the ID {identifier!r}")
        token_of[identifier] = token
    return NodeIds(vocabulary, token_of)


def check_tree_id(tree_id: str) -> None:
    if not _ID_PATTERN.match(tree_id):
        raise EvobtError(f"tree ID {tree_id!r} must be letters, digits and '_', not starting with a digit")


def to_btcpp_xml(tree: Sequence[str], vocabulary: Vocabulary = VOCABULARY, tree_id: str = DEFAULT_TREE_ID) -> str:
    """The tree as a BehaviorTree.CPP v4 XML document (one tree, plus the node model)."""
    check_well_formed(tree, vocabulary)
    check_tree_id(tree_id)
    ids = NodeIds.of(vocabulary)
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<root BTCPP_format="4" main_tree_to_execute="{tree_id}">',
        f'  <BehaviorTree ID="{tree_id}">',
    ]
    open_tags: list[str] = []
    for token in tree:
        indent = "  " * (len(open_tags) + 2)
        if token in (SEQUENCE, FALLBACK):
            if len(open_tags) == MAX_CONTROL_DEPTH:
                raise EvobtError(f"the tree nests control nodes deeper than {MAX_CONTROL_DEPTH} levels")
            tag = REACTIVE_SEQUENCE if token == SEQUENCE else REACTIVE_FALLBACK
            open_tags.append(tag)
            lines.append(f"{indent}<{tag}>")
        elif token == UP:
            tag = open_tags.pop()
            lines.append(f"{'  ' * (len(open_tags) + 2)}</{tag}>")
        else:
            lines.append(f"{indent}<{ids.id_of(token)} name={quoteattr(token)}/>")
    lines.append("  </BehaviorTree>")
    lines.append("  <TreeNodesModel>")
    for token in vocabulary.actions:
        lines.append(f'    <Action ID="{ids.id_of(token)}"/>')
    for token in vocabulary.conditions:
        lines.append(f'    <Condition ID="{ids.id_of(token)}"/>')
    lines.append("  </TreeNodesModel>")
    lines.append("</root>")
    return "\n".join(lines) + "\n"
