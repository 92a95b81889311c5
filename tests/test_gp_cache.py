"""The fitness cache: first sight, the 1/n² re-evaluation rule, batching, restore."""

from __future__ import annotations

import pytest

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
    assert (copy.counts, copy.sums, copy.squares) == (cache.counts, cache.sums, cache.squares)
    assert copy.fitness(A) == cache.fitness(A) and copy.interval(B) == cache.interval(B)
    assert ("tuck",) in copy.scored and A in copy.scored and ("up",) not in copy.scored
    with pytest.raises(KeyError):
        copy.fitness(("tuck",))  # only that it was scored is kept


def test_forgotten_genomes_stay_scored_and_only_the_kept_keep_their_entries() -> None:
    cache = FitnessCache(RecordingScorer(), reevaluate=False)
    genomes = [("localise",) * n for n in range(1, 30)]
    for genome in genomes:
        cache.request(genome, RandomStream(0))
    cache.resolve()
    assert cache.scored is cache.counts  # nothing forgotten: the plain dict, the fastest lookup
    kept = genomes[:3]
    assert cache.forget(set(kept)) == len(genomes) - 3
    assert set(cache.counts) == set(kept) == set(cache.sums) == set(cache.squares)
    assert all(genome in cache.scored for genome in genomes) and len(cache.scored) == len(genomes)
    assert ("tuck",) not in cache.scored


def test_a_fingerprint_is_the_same_in_every_process() -> None:
    import os
    import subprocess
    import sys

    from evobt.gp.fingerprints import fingerprint

    code = "from evobt.gp.fingerprints import fingerprint; print(fingerprint(('f(', 'have_block?', 'pick', ')')))"
    seen = {
        subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                       env={**os.environ, "PYTHONHASHSEED": seed}).stdout.strip()
        for seed in ("1", "2")
    }
    assert seen == {str(fingerprint(("f(", "have_block?", "pick", ")")))}
    assert fingerprint(("pick",)) != fingerprint(("place",)) and 0 <= fingerprint(("pick",)) < 2**60


def test_fingerprints_hold_what_was_added_across_merges(monkeypatch: pytest.MonkeyPatch) -> None:
    import evobt.gp.fingerprints as module

    monkeypatch.setattr(module, "RECENT", 7)
    kept = module.Fingerprints()
    genomes = [("localise",) * k for k in range(1, 100)]
    kept.update(genomes)
    assert len(kept) == len(genomes) and all(kept.holds(genome) for genome in genomes)
    assert not any(kept.holds(("tuck",) * k) for k in range(1, 100))
    assert list(kept._sorted) == sorted(kept._sorted) and len(kept._recent) < 7


def test_fingerprints_hold_what_was_added_across_merges_and_nothing_before() -> None:
    from evobt.gp import fingerprints
    from evobt.gp.fingerprints import Fingerprints

    held = Fingerprints()
    assert not held and not held.holds(("pick",))
    genomes = [("s(", f"move_rand_{k}", "pick", ")") for k in range(250)]
    original, fingerprints.RECENT = fingerprints.RECENT, 100  # merge into the sorted array twice
    try:
        held.update(genomes[:200])
    finally:
        fingerprints.RECENT = original
    assert len(held) == 200 and all(held.holds(genome) for genome in genomes[:200])
    assert not any(held.holds(genome) for genome in genomes[200:])
