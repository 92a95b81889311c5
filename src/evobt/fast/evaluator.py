"""The thin Python side of the compiled evaluator: token table, world numbers, entry points.

Importing this module raises :class:`ImportError` when the extension was not built, was
built from older source than the ``_pickplace.c`` beside it, or does not know a token of
the vocabulary; the evaluator registry then simply has no "fast" engine and "auto" uses
"reference".
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

from evobt.fast import _pickplace as _c
from evobt.genome.tokens import FALLBACK, SEQUENCE, UP, Tree
from evobt.rng import RandomStream
from evobt.tasks.pickplace import simulator, world
from evobt.tasks.pickplace.behaviors import ARM_ACTIONS, MOVE_ACTIONS, VOCABULARY
from evobt.tasks.pickplace.episode import score_episode
from evobt.tasks.pickplace.faults import FaultLevel
from evobt.tasks.pickplace.fitness import CostWeights
from evobt.tasks.pickplace.settings import PickPlaceSettings

TreeInput = Sequence[str] | bytes
"""A tree as its tokens, or as the bytes of :func:`encode`."""

TOKENS: tuple[str, ...] = (SEQUENCE, FALLBACK, UP, *VOCABULARY.leaves)
"""Token of each code: code ``k`` stands for ``TOKENS[k]``."""
CODES: dict[str, int] = {token: code for code, token in enumerate(TOKENS)}

_CONDITION_KINDS = {
    "have_block?": _c.KIND_HAVE_BLOCK,
    "not_have_block?": _c.KIND_NOT_HAVE_BLOCK,
    "localised?": _c.KIND_LOCALISED,
    "tucked?": _c.KIND_TUCKED,
    "task_done?": _c.KIND_TASK_DONE,
}
_SHARED_NUMBERS = {
    "HEAD_DOWN": simulator.HEAD_DOWN,
    "HEAD_UP": simulator.HEAD_UP,
    "ARM_STRETCHED": simulator.ARM_STRETCHED,
    "ARM_TUCKED": simulator.ARM_TUCKED,
    "ARM_UP": simulator.ARM_UP,
    "ARM_DOWN": simulator.ARM_DOWN,
    "ARM_PICK": simulator.ARM_PICK,
    "ARM_PLACE": simulator.ARM_PLACE,
    "NO_CUBE": simulator.NO_CUBE,
    "SPAWN": world.SPAWN,
    "PICK_TABLE_0": world.PICK_TABLE_0,
    "PICK_TABLE_1": world.PICK_TABLE_1,
    "PICK_TABLE_2": world.PICK_TABLE_2,
    "PLACE_TABLE": world.PLACE_TABLE,
    "ELSEWHERE": world.ELSEWHERE,
}


def _kind(token: str) -> tuple[int, int]:
    """What the compiled engine does for ``token``: (kind, parameter)."""
    if token == SEQUENCE:
        return _c.KIND_SEQUENCE, 0
    if token == FALLBACK:
        return _c.KIND_FALLBACK, 0
    if token == UP:
        return _c.KIND_CLOSE, 0
    if token in _CONDITION_KINDS:
        return _CONDITION_KINDS[token], 0
    if token.startswith("cube") and token.endswith("_placed?"):
        return _c.KIND_CUBE_PLACED, int(token[4])
    if token.startswith("table") and token.endswith("_visited?"):
        return _c.KIND_TABLE_VISITED, int(token[5])
    if token == "localise":
        return _c.KIND_LOCALISE, 0
    if token == "up":
        return _c.KIND_HEAD_UP, 0
    if token == "down":
        return _c.KIND_HEAD_DOWN, 0
    if token in ARM_ACTIONS:
        return _c.KIND_ARM, ARM_ACTIONS[token]
    if token == "pick":
        return _c.KIND_PICK, 0
    if token == "place":
        return _c.KIND_PLACE, 0
    if token in MOVE_ACTIONS:
        target, safe = MOVE_ACTIONS[token]
        return (_c.KIND_SAFE_MOVE if safe else _c.KIND_MOVE), target
    raise ImportError(f"the compiled evaluator does not know the token {token!r}")


def _check_build() -> None:
    """An extension built from other source than the one beside it (a stale build) is not used."""
    source = Path(__file__).with_name("_pickplace.c")
    built_from = getattr(_c, "SOURCE_SHA256", None)
    if built_from is None or (source.exists() and hashlib.sha256(source.read_bytes()).hexdigest() != built_from):
        raise ImportError("the compiled evaluator was built from older source; rebuild it with `make install`")


def _configure() -> None:
    for name, value in _SHARED_NUMBERS.items():
        if getattr(_c, name) != value:
            raise ImportError(f"the compiled evaluator numbers {name} {getattr(_c, name)}, the simulator {value}")
    if len(TOKENS) > _c.MAX_TOKENS:
        raise ImportError("the vocabulary is larger than the compiled evaluator's token table")
    w = CostWeights()
    _c.configure(
        CODES,
        [_kind(token) for token in TOKENS],
        world.POSES,
        world.CUBE_SPAWNS,
        world.CUBE_GOAL,
        world.INITIAL_ESTIMATE,
        world.VELOCITY,
        world.SAFE_DETOUR_M,
        world.PICK_REACH_M,
        world.HELD_CUBE_OFFSET_M,
        (w.length, w.cube_goal, w.localisation, w.robot_cube, w.time, w.not_completed, w.cube_at_goal, w.cube_held),
    )


_check_build()
_configure()


def encode(tree: Sequence[str]) -> bytes:
    """The compact form of a tree: one byte per token (see :data:`TOKENS`)."""
    return bytes(CODES[token] for token in tree)


def decode(codes: bytes) -> Tree:
    """The tokens of an encoded tree."""
    return tuple(TOKENS[code] for code in codes)


def _fault_numbers(faults: FaultLevel) -> tuple[float, float, float, float, float]:
    return (faults.locfail, faults.pickfail, faults.placefail, faults.drop, faults.lost)


def score_batch(
    trees: Sequence[TreeInput], settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
) -> tuple[list[float], list[bool]]:
    """Fitness and completion of ``trees[k]`` in episode ``episodes[k]``, for every ``k``, in one call.

    A tree object that appears several times in a row is compiled once.
    """
    try:
        return _c.score_batch(trees, settings.scenario, _fault_numbers(settings.faults), settings.delta, seed, episodes)
    except _c.TreeTooDeep:
        return _score_in_python(trees, settings, seed, episodes)


def score_each(
    trees: Sequence[TreeInput], settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
) -> list[tuple[list[float], list[bool]]]:
    """Every tree on the same ``episodes``, in one call: per tree (fitness list, completed list)."""
    count = len(episodes)
    fitness, completed = score_batch(
        [tree for tree in trees for _ in range(count)], settings, seed, list(episodes) * len(trees)
    )
    return [(fitness[k : k + count], completed[k : k + count]) for k in range(0, len(fitness), count)]


class FastEvaluator:
    """The compiled whole-episode engine; results identical to ``reference``."""

    name = "fast"

    def score(
        self, tree: TreeInput, settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
    ) -> tuple[list[float], list[bool]]:
        try:
            return _c.score(tree, settings.scenario, _fault_numbers(settings.faults), settings.delta, seed, episodes)
        except _c.TreeTooDeep:
            return _score_in_python([tree] * len(episodes), settings, seed, episodes)

    def score_batch(
        self, trees: Sequence[TreeInput], settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
    ) -> tuple[list[float], list[bool]]:
        """Entry ``k`` is ``trees[k]`` in episode ``episodes[k]``: see :func:`score_batch`."""
        return score_batch(trees, settings, seed, episodes)


def _score_in_python(
    trees: Sequence[TreeInput], settings: PickPlaceSettings, seed: int, episodes: Sequence[int]
) -> tuple[list[float], list[bool]]:
    """The readable engine, for trees nested deeper than the compiled recursion allows."""
    fitness: list[float] = []
    completed: list[bool] = []
    for tree, episode in zip(trees, episodes, strict=True):
        tokens = decode(tree) if isinstance(tree, bytes) else tuple(tree)
        stream = RandomStream.for_episode(seed, episode)
        outcome = score_episode(tokens, settings.scenario, settings.faults, settings.delta, stream)
        fitness.append(outcome.fitness)
        completed.append(outcome.completed)
    return fitness, completed
