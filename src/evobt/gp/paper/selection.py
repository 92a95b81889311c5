"""Selection as in the paper's GP: a knockout tournament, and elitism.

The tournament is a bracket: the entrants are shuffled, padded with losing dummies to
``n_winners`` times a power of two, and halved by pairwise matches (the fitter of two
neighbours goes on; a tie goes to the first) until ``n_winners`` remain. Every winner
is a different entrant.
"""

from __future__ import annotations

from collections.abc import Sequence

from evobt.rng import RandomStream

_DUMMY = -1


def tournament(fitness: Sequence[float], n_winners: int, rng: RandomStream) -> list[int]:
    """Indices of ``n_winners`` distinct winners among ``range(len(fitness))``."""
    count = len(fitness)
    if not 0 < n_winners <= count:
        raise ValueError(f"cannot pick {n_winners} winners from {count} entrants")
    size = n_winners
    while size < count:
        size *= 2
    entrants = list(range(count))
    rng.shuffle(entrants)
    for slot in range(size - count):
        entrants.insert(slot * 2, _DUMMY)
    while len(entrants) > n_winners:
        winners = []
        for pair in range(0, len(entrants), 2):
            a, b = entrants[pair], entrants[pair + 1]
            if a == _DUMMY or (b != _DUMMY and fitness[a] < fitness[b]):
                winners.append(b)
            else:
                winners.append(a)
        entrants = winners
    return entrants


def elites(fitness: Sequence[float], count: int) -> list[int]:
    """Indices of the ``count`` fittest, best first; ties keep the earlier index."""
    # a stable sort keeps equal keys in index order, reversed or not
    order = sorted(range(len(fitness)), key=fitness.__getitem__, reverse=True)
    return order[:count]
