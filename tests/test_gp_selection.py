"""The knockout tournament and elitism of the paper's GP."""

from __future__ import annotations

import pytest

from evobt.gp.paper.selection import elites, tournament
from evobt.rng import RandomStream


def test_tournament_winners_are_distinct_and_as_many_as_asked() -> None:
    rng = RandomStream(0)
    fitness = [rng.random() for _ in range(87)]
    for count in (1, 3, 18, 27, 87):
        winners = tournament(fitness, count, rng)
        assert len(winners) == count
        assert len(set(winners)) == count


def test_the_best_always_survives_and_the_worst_never_wins_a_match() -> None:
    rng = RandomStream(1)
    fitness = [float(value) for value in range(30)]
    for _ in range(200):
        winners = tournament(fitness, 12, rng)
        assert 29 in winners
        assert 0 not in winners


def test_selecting_everyone_returns_everyone() -> None:
    assert sorted(tournament([3.0, 1.0, 2.0, 0.0], 4, RandomStream(2))) == [0, 1, 2, 3]


def test_pairs_are_decided_by_fitness() -> None:
    # With two entrants and one winner the fitter one wins whatever the shuffle.
    for seed in range(20):
        assert tournament([-5.0, -1.0], 1, RandomStream(seed)) == [1]


def test_tournament_rejects_impossible_requests() -> None:
    with pytest.raises(ValueError):
        tournament([1.0, 2.0], 3, RandomStream(0))


def test_elites_are_best_first_and_ties_keep_order() -> None:
    assert elites([1.0, 5.0, 5.0, 3.0], 3) == [1, 2, 3]


def test_elites_are_ordered_by_fitness_then_index() -> None:
    rng = RandomStream(3)
    for _ in range(500):
        fitness = [float(rng.below(5)) - 2.0 for _ in range(1 + rng.below(40))]
        fitness[0] = -0.0 if fitness[0] == 0.0 else fitness[0]
        expected = sorted(range(len(fitness)), key=lambda index: (-fitness[index], index))
        count = 1 + rng.below(len(fitness))
        assert elites(fitness, count) == expected[:count]
