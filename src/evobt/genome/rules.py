"""The two levels of checking a tree.

*Well-formed* is required everywhere a tree is read: known tokens, brackets that balance
and close the root at the last token, no childless control node, a lone leaf only as the
whole tree. *Valid* adds the paper's structural rules, which learning keeps to: no
Sequence directly under a Sequence nor Fallback under a Fallback, no condition as the
last child, no two identical conditions side by side, and (optionally) every leaf in the
run's pool. Token positions in messages count from 0.
"""

from __future__ import annotations

from collections.abc import Collection, Sequence

from evobt.errors import TreeError
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Vocabulary, is_control


def _unknown_token_message(index: int, token: str, vocabulary: Vocabulary) -> str:
    import difflib  # only for this message: a valid tree never needs it

    known = list(vocabulary.leaves) + [SEQUENCE, FALLBACK, UP]
    near = difflib.get_close_matches(token, known, n=1)
    hint = f"; did you mean {near[0]!r}?" if near else ""
    return f"token {index} {token!r} is not in the vocabulary{hint}"


def check_well_formed(tree: Sequence[str], vocabulary: Vocabulary) -> None:
    """Raise :class:`TreeError` naming the first token that makes ``tree`` no tree."""
    if len(tree) == 0:
        raise TreeError("the tree is empty")
    for index, token in enumerate(tree):
        if not isinstance(token, str):
            raise TreeError(f"token {index} {token!r} is not a string")
        if not vocabulary.knows(token):
            raise TreeError(_unknown_token_message(index, token, vocabulary))
    first = tree[0]
    if len(tree) == 1:
        if is_control(first) or first == UP:
            raise TreeError(f"token 0 {first!r} alone is not a tree; a lone token must be a leaf")
        return
    if first == UP:
        raise TreeError("token 0 ')' closes nothing")
    if not is_control(first):
        raise TreeError(
            f"token 0 {first!r} is a leaf followed by more tokens; "
            f"a tree of several tokens starts with {SEQUENCE!r} or {FALLBACK!r}"
        )
    open_at: list[int] = []
    for index, token in enumerate(tree):
        if is_control(token):
            if index > 0 and not open_at:
                raise TreeError(f"token {index} {token!r} follows the closed root")
            open_at.append(index)
        elif token == UP:
            if not open_at:
                raise TreeError(f"token {index} ')' closes nothing")
            opener = open_at.pop()
            if opener == index - 1:
                raise TreeError(f"token {index} ')' closes {tree[opener]!r} at {opener}, which has no children")
            if not open_at and index != len(tree) - 1:
                raise TreeError(f"token {index} ')' closes the root but tokens follow it")
        elif not open_at:
            raise TreeError(f"token {index} {token!r} follows the closed root")
    if open_at:
        opener = open_at[-1]
        raise TreeError(f"{tree[opener]!r} at {opener} is never closed")


def rule_violations(
    tree: Sequence[str], vocabulary: Vocabulary, pool: Collection[str] | None = None
) -> list[str]:
    """The structural rules a well-formed ``tree`` breaks, one message each."""
    problems: list[str] = []
    open_at: list[int] = []
    for index, token in enumerate(tree):
        parent = open_at[-1] if open_at else None
        if is_control(token):
            if parent is not None and tree[parent] == token:
                kind = "Sequence" if token == SEQUENCE else "Fallback"
                problems.append(f"token {index} {token!r} is a {kind} directly under the {kind} at {parent}")
            open_at.append(index)
            continue
        if token == UP:
            if open_at:
                open_at.pop()
            continue
        if pool is not None and token not in pool:
            problems.append(f"token {index} {token!r} is not in the pool of this run")
        if vocabulary.is_condition(token):
            following = tree[index + 1] if index + 1 < len(tree) else None
            if following == UP and parent is not None:
                problems.append(f"token {index} {token!r} is the last child of {tree[parent]!r} at {parent}")
            elif following == token:
                problems.append(f"token {index} {token!r} is followed by the same condition")
    return problems


def is_valid(tree: Sequence[str], vocabulary: Vocabulary, pool: Collection[str] | None = None) -> bool:
    """Well-formed and free of structural violations."""
    try:
        check_well_formed(tree, vocabulary)
    except TreeError:
        return False
    return not rule_violations(tree, vocabulary, pool)
