"""Trees as token tuples: alphabet, forms, checks and subtree spans."""

from evobt.genome.forms import (
    read_tree,
    read_valid_tree,
    tokens_from_json,
    tokens_from_text,
    tree_to_json,
    tree_to_text,
)
from evobt.genome.rules import check_well_formed, is_valid, rule_violations
from evobt.genome.spans import child_starts, parent_of, subtree_end
from evobt.genome.tokens import (
    CONTROL_TOKENS,
    FALLBACK,
    SEQUENCE,
    UP,
    Tree,
    Vocabulary,
    is_condition_name,
    is_control,
    tree_length,
)

__all__ = [
    "CONTROL_TOKENS",
    "FALLBACK",
    "SEQUENCE",
    "UP",
    "Tree",
    "Vocabulary",
    "check_well_formed",
    "child_starts",
    "is_condition_name",
    "is_control",
    "is_valid",
    "parent_of",
    "read_tree",
    "read_valid_tree",
    "rule_violations",
    "subtree_end",
    "tokens_from_json",
    "tokens_from_text",
    "tree_length",
    "tree_to_json",
    "tree_to_text",
]
