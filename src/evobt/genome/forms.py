"""Reading and writing trees: the text form and the JSON form.

Text: tokens separated by white space, ``f( task_done? s( localise ... ) )``.
JSON: a list of token strings, ``["f(", "task_done?", ...]``. Both read into the same
token tuple; :func:`read_tree` tells them apart by the leading ``[``.
"""

from __future__ import annotations

import json
from collections.abc import Collection

from evobt.errors import TreeError
from evobt.genome.rules import check_well_formed, rule_violations
from evobt.genome.tokens import Tree, Vocabulary

MAX_TREE_TOKENS = 100_000


def tokens_from_text(text: str) -> Tree:
    """Split the text form into tokens, without checking them."""
    return tuple(text.split())


def tokens_from_json(text: str) -> Tree:
    """Decode the JSON form into tokens, without checking them."""
    try:
        value = json.loads(text)
    except (ValueError, RecursionError) as exc:
        # ValueError covers JSONDecodeError and also integers too long to convert.
        raise TreeError(f"the tree is not valid JSON: {exc}") from None
    if not isinstance(value, list):
        raise TreeError("a JSON tree must be a list of token strings")
    for index, token in enumerate(value):
        if not isinstance(token, str):
            raise TreeError(f"token {index} {token!r} is not a string")
    return tuple(value)


def read_tree(text: str, vocabulary: Vocabulary) -> Tree:
    """Parse either form and check that it is well-formed."""
    stripped = text.strip()
    if len(stripped) > MAX_TREE_TOKENS * 64:
        raise TreeError("the tree is too large")
    tokens = tokens_from_json(stripped) if stripped.startswith("[") else tokens_from_text(stripped)
    if len(tokens) > MAX_TREE_TOKENS:
        raise TreeError(f"the tree has {len(tokens)} tokens; at most {MAX_TREE_TOKENS} are read")
    check_well_formed(tokens, vocabulary)
    return tokens


def read_valid_tree(text: str, vocabulary: Vocabulary, pool: Collection[str] | None = None) -> Tree:
    """Parse either form and refuse a tree that learning could not hold: the first
    structural rule it breaks (or leaf outside ``pool``) is named, with its position."""
    tree = read_tree(text, vocabulary)
    problems = rule_violations(tree, vocabulary, pool)
    if problems:
        raise TreeError(problems[0])
    return tree


def tree_to_text(tree: Tree) -> str:
    return " ".join(tree)


def tree_to_json(tree: Tree) -> str:
    return json.dumps(list(tree))
