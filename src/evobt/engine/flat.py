"""A tree compiled once into flat arrays, and the tick loop over them: the engine's fast path.

:func:`~evobt.engine.episode.run_episode` over :func:`~evobt.engine.build.build_tree` is the
definition of ticking a tree; it builds node objects anew for every episode. The tick
semantics depend only on the tree's shape, so a :class:`FlatTree` holds that shape once
per tree (:func:`flat_tree` keeps the latest ones), and :meth:`FlatTree.play` runs an
episode with the same calls to the same behaviors, in the same order, and the same ticks
(``tests/test_engine_flat.py`` compares the two on many trees and tasks).

Nodes are numbered in token order. The subtree of node ``i`` is the range
``[i, ends[i])``: a control node's first child is ``i + 1``, each next child starts
where the one before ends. The whole state of an episode is one number per node: a
leaf's status, a control node's previous child (its number + 1; 0 when it has none).
Halting a node resets its whole subtree, so halting the later siblings of a child zeroes
the range from that child's end to its parent's end. (Halting skips siblings that are
INVALID, which the definition does too; an INVALID control node is a subtree that is all
INVALID, so resetting it changes nothing.)

Statuses are the numbers of :class:`~evobt.engine.status.Status`. An ``update`` that
returns something else counts as the first of RUNNING, SUCCESS and FAILURE it equals
(``==``), and as INVALID (neither deciding nor running) when it equals none of them;
the node objects compare the same way, so a value that equals at most one status (any
number, ``None``, a string) gives the same episode. A behavior that raises ends the
episode with its exception, as there.

The loop runs compiled (``_tick.c``, built by ``setup.py`` where a C compiler is found)
or, when that is not built, in Python (:func:`play_python`); both give the same ticks.
The compiled loop runs the engine's own behaviors (:class:`~evobt.engine.leaves.Condition`,
:class:`~evobt.engine.leaves.TwoTickAction`) itself, calling what their methods call.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from evobt.engine.episode import EpisodeLimits
from evobt.engine.leaves import Condition, TwoTickAction
from evobt.engine.nodes import Behavior
from evobt.engine.status import Status
from evobt.genome.tokens import CONTROL_TOKENS, SEQUENCE, UP

LEAF, SEQUENCE_NODE, FALLBACK_NODE = 0, 1, 2
INVALID, RUNNING, SUCCESS, FAILURE = (int(status) for status in Status)
DECISIVE = (None, FAILURE, SUCCESS)
"""The status that makes a control node of each kind return at once (besides RUNNING)."""
EXHAUSTED = (None, SUCCESS, FAILURE)
"""What a control node of each kind returns when no child decided."""
_DECIDING = (Status.RUNNING, Status.SUCCESS, Status.FAILURE)
CACHED_TREES = 4096


def _load_compiled() -> Any:
    """The compiled loop, or None when it was not built or was built from other source."""
    try:
        from evobt.engine import _tick
    except ImportError:
        return None
    source = Path(__file__).with_name("_tick.c")
    if source.exists() and hashlib.sha256(source.read_bytes()).hexdigest() != _tick.SOURCE_SHA256:
        return None
    _tick.bind(*Status, Condition, TwoTickAction)
    return _tick


_compiled = _load_compiled()
COMPILED = _compiled is not None
"""Whether the compiled loop is built here (else every episode runs the Python loop)."""


class FlatTree:
    """The shape of one well-formed tree: per node its kind and where its subtree ends."""

    __slots__ = ("ends", "kinds", "leaf_of", "leaves", "program")

    def __init__(self, kinds: tuple[int, ...], ends: tuple[int, ...], leaves: tuple[str, ...]) -> None:
        self.kinds = kinds
        self.ends = ends
        self.leaves = leaves
        """The leaf tokens in tree order: the order in which behaviors are made and passed."""
        positions = [node for node, kind in enumerate(kinds) if kind == LEAF]
        leaf_of = [-1] * len(kinds)
        for index, node in enumerate(positions):
            leaf_of[node] = index
        self.leaf_of = tuple(leaf_of)
        self.program = _compiled.Program(bytes(kinds), ends) if _compiled is not None else None

    def play(self, behaviors: Sequence[Behavior], limits: EpisodeLimits, compiled: bool | None = None) -> int:
        """One episode with one behavior per leaf (in :attr:`leaves` order); the number of ticks.

        ``compiled`` None uses the compiled loop where built (and the limits are whole
        numbers), False the Python loop, True requires the compiled one."""
        program = self.program
        if program is not None and compiled is not False:
            ticks = program.play(behaviors, limits)
            if ticks is not None:
                return ticks
        elif compiled:
            raise ImportError("the compiled tick loop is not built (or was built from older source); "
                              "run `make install`")
        if len(behaviors) != len(self.leaves):
            raise ValueError(f"{len(self.leaves)} leaves need as many behaviors, not {len(behaviors)}")
        return play_python(self, behaviors, limits)


def flat_tree(tree: Sequence[str]) -> FlatTree | None:
    """The flat form of ``tree``, or None when it is not a well-formed tree (the node
    objects then say what is wrong). The latest trees are kept, so a tree scored on many
    episodes is flattened once; the same tuple asked again in a row is not even looked up."""
    global _latest
    latest = _latest
    if tree is latest[0]:
        return latest[1]
    try:
        flat = _flatten(tuple(tree))
    except TypeError:  # a token that cannot be hashed: not a tree the cache can hold
        return None
    if type(tree) is tuple:
        _latest = (tree, flat)
    return flat


_latest: tuple[object, FlatTree | None] = (None, None)


@functools.lru_cache(maxsize=CACHED_TREES)
def _flatten(tree: tuple[str, ...]) -> FlatTree | None:
    kinds: list[int] = []
    ends: list[int] = []
    leaves: list[str] = []
    open_nodes: list[int] = []
    roots = 0
    for token in tree:
        if token in CONTROL_TOKENS:
            roots += not open_nodes
            open_nodes.append(len(kinds))
            kinds.append(SEQUENCE_NODE if token == SEQUENCE else FALLBACK_NODE)
            ends.append(len(kinds))
        elif token == UP:
            if not open_nodes or ends[open_nodes[-1]] == len(kinds):
                return None  # a ")" with nothing open, or closing a node without children
            ends[open_nodes.pop()] = len(kinds)
        else:
            roots += not open_nodes
            kinds.append(LEAF)
            ends.append(len(kinds))
            leaves.append(token)
    if roots != 1 or open_nodes:
        return None
    return FlatTree(tuple(kinds), tuple(ends), tuple(leaves))


def play_python(flat: FlatTree, behaviors: Sequence[Behavior], limits: EpisodeLimits) -> int:
    """The episode loop of :func:`~evobt.engine.episode.run_episode`, over the flat tree."""
    state = [INVALID] * len(flat.kinds)
    ticks = failures = successes = 0
    while ticks < limits.max_ticks:
        status = _tick(flat, behaviors, state)
        ticks += 1
        if status == SUCCESS:
            successes += 1
            if successes >= limits.successes_in_a_row:
                break
        else:
            successes = 0
            if status == FAILURE:
                failures += 1
                if failures >= limits.max_failures:
                    break
    return ticks


def _status_of(result: object) -> int:
    """The status a value returned by ``update`` counts as (see the module's docstring)."""
    if type(result) is Status:
        return result
    for status in _DECIDING:
        if result == status:
            return status
    return Status.INVALID


def _tick(flat: FlatTree, behaviors: Sequence[Behavior], state: list[int]) -> int:
    """One tick of the root: down to a leaf, tick it, then up until a node returns or a
    next sibling is to be ticked; ``path`` holds the control nodes being ticked."""
    kinds, ends, leaf_of = flat.kinds, flat.ends, flat.leaf_of
    path: list[int] = []
    node = 0
    while True:
        while kinds[node] != LEAF:
            path.append(node)
            node += 1
        behavior = behaviors[leaf_of[node]]
        if state[node] != RUNNING:
            behavior.initialise()
        result = state[node] = _status_of(behavior.update())
        while path:
            parent = path[-1]
            if result == RUNNING or result == DECISIVE[kinds[parent]]:
                if state[parent] != node + 1:
                    state[parent] = node + 1
                    start, stop = ends[node], ends[parent]
                    state[start:stop] = [INVALID] * (stop - start)
                path.pop()
                node = parent
            elif ends[node] < ends[parent]:
                node = ends[node]
                break
            else:
                state[parent] = node + 1
                result = EXHAUSTED[kinds[parent]]
                path.pop()
                node = parent
        else:
            return result
