"""The fitness cache: first sight, the 1/n² re-evaluation rule, batching, restore."""

from __future__ import annotations

from evobt.gp.cache import FitnessCache
from evobt.rng import RandomStream

A = ("pick",)
B = ("place",)


class RecordingScorer:
    """Scores episode k of a genome as a value that names both, and records the batches."""

    def __init__(self) -> None:
        self.batches: list[list[tuple[tuple[str, ...], int]]] = []

    def __call__(self, genomes, episodes):
        self.batches.append(list(zip(genomes, episodes, strict=True)))
        return [len(g[0]) * 100.0 + k for g, k in zip(genomes, episodes, strict=True)], [False] * len(genomes)


def test_new_genomes_are_scored_once_in_one_batch() -> None:
    scorer = RecordingScorer()
    cache = FitnessCache(scorer, reevaluate=False)
    rng = RandomStream(0)
    for genome in (A, B, A):
        cache.request(genome, rng)
    cache.resolve()
    assert scorer.batches == [[(A, 0), (B, 0)]]
    assert cache.fitness(A) == 400.0
    assert cache.episodes == 2


def test_without_reevaluation_a_cached_genome_is_never_scored_again() -> None:
    scorer = RecordingScorer()
    cache = FitnessCache(scorer, reevaluate=False)
    rng = RandomStream(0)
    for _ in range(50):
        cache.request(A, rng)
        cache.resolve()
    assert cache.evaluations(A) == 1


def test_reevaluation_happens_with_probability_one_over_n_squared() -> None:
    scorer = RecordingScorer()
    cache = FitnessCache(scorer, reevaluate=True)
    rng = RandomStream(5)
    cache.request(A, rng)
    cache.resolve()
    # After one evaluation, the next request re-evaluates with probability 1: n = 1.
    cache.request(A, rng)
    cache.resolve()
    assert cache.evaluations(A) == 2
    trials = 20000
    for _ in range(trials):
        cache.request(A, rng)
        cache.resolve()
    # With rate 1/n² per request, n grows like (3 * requests) ** (1/3): about 39 here.
    assert 30 < cache.evaluations(A) < 50
    episodes = [k for batch in scorer.batches for _, k in batch]
    assert episodes == list(range(cache.evaluations(A)))


def test_fitness_is_the_mean_of_all_evaluations() -> None:
    cache = FitnessCache(RecordingScorer(), reevaluate=True)
    rng = RandomStream(0)
    cache.request(A, rng)
    cache.resolve()
    cache.request(A, rng)
    cache.resolve()
    assert cache.fitness(A) == (400.0 + 401.0) / 2


def test_restored_entries_and_scored_genomes_give_the_same_cache() -> None:
    cache = FitnessCache(RecordingScorer(), reevaluate=True)
    rng = RandomStream(3)
    for genome in (A, B, A, A, B):
        cache.request(genome, rng)
        cache.resolve()
    assert cache.touched == {A, B}
    copy = FitnessCache(RecordingScorer(), reevaluate=True)
    copy.restore_scored([A, B, ("tuck",)])
    copy.restore_entries([(A, *cache.entry(A)), (B, 1, 0.0, 0.0), (B, *cache.entry(B))])
    assert (copy.counts, copy.sums, copy.squares) == ({**cache.counts, ("tuck",): 1}, cache.sums, cache.squares)
    assert copy.fitness(A) == cache.fitness(A) and copy.interval(B) == cache.interval(B)
