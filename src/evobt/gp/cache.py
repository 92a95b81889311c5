"""The fitness cache: every genome's evaluations so far, and the re-evaluation rule.

A genome is scored once on first sight. In stochastic settings a cached genome is
scored again with probability 1/n² after n evaluations (the paper's rule), and its
fitness is the mean of all its evaluations. The n-th evaluation of a genome is episode
n of the run's seed, so it is the same whatever else was evaluated.

Requests are collected first and scored together in one batch (see :meth:`request` and
:meth:`resolve`), which keeps the compiled evaluator busy and the results identical to
scoring them one by one.

A checkpoint saves the whole entries (count, sum, sum of squares) of the genomes a
search still holds and, for the others, often only that they were scored (see
:mod:`evobt.learn.checkpoint`); :meth:`restore_scored` and :meth:`restore_entries` put
them back.

Memory: a search refuses offspring it has scored before, so it must know every genome it
ever scored, some millions in a long run. Of a genome that has left the search and cannot
come back, only that it was scored matters; :meth:`FitnessCache.forget` keeps just its
fingerprint (:mod:`evobt.gp.fingerprints`, 8 bytes where a whole entry takes about 350),
and :attr:`FitnessCache.scored` answers for both kinds. Asking the fingerprints costs more
than asking the entries, so a run forgets only once it holds :data:`ENTRIES_KEPT`.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Iterable, Sequence

from evobt.genome.tokens import Tree
from evobt.gp.compiled import compiled_module
from evobt.gp.fingerprints import Fingerprints
from evobt.rng import RandomStream
from evobt.stats import Z95

BatchScorer = Callable[[Sequence[Tree], Sequence[int]], tuple[Sequence[float], Sequence[bool]]]


def on_common_episodes(
    scorer: BatchScorer, trees: Sequence[Tree], episodes: Sequence[int]
) -> list[tuple[list[float], list[bool]]]:
    """Each tree's fitness and completion on the same ``episodes``, in one batch."""
    count = len(episodes)
    fitness, completed = scorer([tree for tree in trees for _ in range(count)], list(episodes) * len(trees))
    return [
        (list(fitness[k : k + count]), list(completed[k : k + count])) for k in range(0, len(trees) * count, count)
    ]


ENTRIES_KEPT = 1_500_000
"""Entries a run keeps before it forgets those of genomes that left its search (about 600 MB):
more than a default run of 5 million episodes (about 650 000 genomes) holds, so it never
pays for asking the fingerprints; a deterministic run of 8000 generations (about 1.7
million) forgets near its end. With 2 million, a run of 50 million episodes peaked at
1.01 GB."""


class ScoredGenomes:
    """Every genome a cache has scored: those with entries, and the fingerprints of those it forgot."""

    __slots__ = ("counts", "forgotten")

    def __init__(self, counts: dict[Tree, int], forgotten: Fingerprints) -> None:
        self.counts = counts
        self.forgotten = forgotten

    def __contains__(self, genome: object) -> bool:
        return genome in self.counts or self.forgotten.holds(genome)  # type: ignore[arg-type]

    def __len__(self) -> int:
        return len(self.counts) + len(self.forgotten)


class FitnessCache:
    """Sums and counts of evaluations per genome, plus the pending batch."""

    def __init__(self, scorer: BatchScorer, reevaluate: bool, compiled: bool | None = None) -> None:
        self.scorer = scorer
        self.reevaluate = reevaluate
        self.sums: dict[Tree, float] = {}
        self.squares: dict[Tree, float] = {}
        self.counts: dict[Tree, int] = {}
        self.episodes = 0
        self.touched: set[Tree] = set()
        """Genomes evaluated since a run folder last recorded them (it clears the set)."""
        self.forgotten = Fingerprints()
        """Fingerprints of genomes scored before whose entries were let go (:meth:`forget`)."""
        self._scored = ScoredGenomes(self.counts, self.forgotten)
        self._pending: list[tuple[Tree, int]] = []
        self._ranges: list[tuple[Tree, int, int]] = []
        fast = compiled_module(compiled)
        self._compiled = fast

    @property
    def scored(self) -> Collection[Tree]:
        """Every genome scored so far, for refusing offspring: the entries themselves until
        some are forgotten (the faster lookup), then both kinds."""
        return self._scored if self.forgotten else self.counts

    def forget(self, keep: Collection[Tree]) -> int:
        """Let go of the entries of every genome not in ``keep``, keeping only that it was
        scored; the search must never read or score again a genome it does not keep.
        Returns how many were let go."""
        counts, sums, squares, forgotten = self.counts, self.sums, self.squares, self.forgotten
        gone = [genome for genome in counts if genome not in keep]
        for genome in gone:
            forgotten.add(genome)
            del counts[genome]
            sums.pop(genome, None)
            squares.pop(genome, None)
        return len(gone)

    def request(self, genome: Tree, rng: RandomStream) -> None:
        """Schedule an evaluation if the genome is new, or if the 1/n² draw says so."""
        self.request_all((genome,), rng)

    def request_all(self, genomes: Iterable[Tree], rng: RandomStream) -> None:
        """:meth:`request` for each genome in turn (one draw per cached genome if re-evaluating).

        The compiled loop, where built, does the same on the same dicts.
        """
        if self._compiled is not None and self._plain_dicts():
            self._compiled.request_all(self.counts, self.sums, self._pending, genomes, rng, self.reevaluate)
            return
        counts = self.counts
        sums = self.sums
        pending = self._pending
        reevaluate = self.reevaluate
        for genome in genomes:
            count = counts.get(genome, 0)
            if count and not (reevaluate and rng.random() < 1.0 / (count * count)):
                continue
            counts[genome] = count + 1
            if not count:
                sums.setdefault(genome, 0.0)
            pending.append((genome, count))

    def request_up_to(self, genomes: Iterable[Tree], evaluations: int) -> None:
        """Schedule what each genome lacks of ``evaluations`` in all (no random draw).

        Its missing evaluations are episodes ``count .. evaluations - 1``, so two genomes
        brought to the same count have met the same episodes (common random numbers).
        They are kept as one range per genome, and scored after the single requests.
        The compiled loop, where built, does the same on the same dicts.
        """
        if self._compiled is not None and self._plain_dicts():
            self._compiled.request_up_to(self.counts, self.sums, self._ranges, genomes, evaluations)
            return
        counts = self.counts
        sums = self.sums
        ranges = self._ranges
        for genome in genomes:
            count = counts.get(genome, 0)
            if count >= evaluations:
                continue
            counts[genome] = evaluations
            if not count:
                sums.setdefault(genome, 0.0)
            ranges.append((genome, count, evaluations))

    def resolve(self) -> None:
        """Score every pending evaluation in one batch (a genome's episodes in a row)."""
        if not self._pending and not self._ranges:
            return
        genomes = [genome for genome, _ in self._pending]
        indices = [episode for _, episode in self._pending]
        for genome, start, stop in self._ranges:
            genomes.extend([genome] * (stop - start))
            indices.extend(range(start, stop))
        fitness, _completed = self.scorer(genomes, indices)
        sums = self.sums
        squares = self.squares
        single = len(self._pending)
        for genome, value in zip(genomes[:single], fitness[:single], strict=True):
            sums[genome] += value
            squares[genome] = squares.get(genome, 0.0) + value * value
        if self._compiled is not None and self._plain_dicts():
            self._compiled.add_ranges(sums, squares, self._ranges, fitness, single)
        else:
            position = single
            for genome, start, stop in self._ranges:
                total = sums[genome]
                square = squares.get(genome, 0.0)
                for value in fitness[position : position + stop - start]:  # in order, as one by one
                    total += value
                    square += value * value
                sums[genome] = total
                squares[genome] = square
                position += stop - start
        self.touched.update(genomes)
        self.episodes += len(genomes)
        self._pending.clear()
        self._ranges.clear()

    def _plain_dicts(self) -> bool:
        """Whether the entries are plain dicts, which the compiled loops work on (a test may swap in others)."""
        return type(self.counts) is dict and type(self.sums) is dict and type(self.squares) is dict

    def fitness(self, genome: Tree) -> float:
        return self.sums[genome] / self.counts[genome]

    def episode_values(self, genome: Tree, count: int) -> list[float]:
        """The genome's fitness on each of episodes ``0 .. count - 1``, scored anew (the cache
        keeps sums only); its entry is brought up to ``count`` episodes by them, in order."""
        fitness, _completed = self.scorer([genome] * count, range(count))
        values = [float(value) for value in fitness]
        self.episodes += count
        have = self.counts.get(genome, 0)
        if have < count:
            total, square = self.sums.get(genome, 0.0), self.squares.get(genome, 0.0)
            for value in values[have:]:
                total += value
                square += value * value
            self.counts[genome], self.sums[genome], self.squares[genome] = count, total, square
        self.touched.add(genome)
        return values

    def fitness_of(self, genomes: Iterable[Tree]) -> list[float]:
        """:meth:`fitness` of each genome, in order."""
        sums = self.sums
        counts = self.counts
        return [sums[genome] / counts[genome] for genome in genomes]

    def evaluations(self, genome: Tree) -> int:
        return self.counts.get(genome, 0)

    def interval(self, genome: Tree) -> tuple[float, float]:
        """A 95 % normal interval of the genome's mean fitness (zero width after one evaluation)."""
        count = self.counts[genome]
        mean = self.sums[genome] / count
        if count < 2:
            return (mean, mean)
        variance = max(0.0, (self.squares[genome] - count * mean * mean) / (count - 1))
        half = Z95 * math.sqrt(variance / count)
        return (mean - half, mean + half)

    def entry(self, genome: Tree) -> tuple[int, float, float]:
        """(evaluations, sum, sum of squares) of a scored genome, as a checkpoint saves it."""
        return self.counts[genome], self.sums[genome], self.squares[genome]

    def restore_entries(self, entries: Iterable[tuple[Tree, int, float, float]]) -> None:
        """Put back entries as :meth:`entry` gave them (a later entry of a genome replaces an earlier one)."""
        counts, sums, squares = self.counts, self.sums, self.squares
        for genome, count, total, square in entries:
            counts[genome] = count
            sums[genome] = total
            squares[genome] = square

    def restore_scored(self, genomes: Iterable[Tree]) -> None:
        """Mark genomes as scored when only that matters: a search that never scores a genome
        again once it has left refuses them as offspring and reads nothing else of them.

        Only their fingerprints are kept (as :meth:`forget` keeps them), so any other use
        fails loudly; restore the entries of the genomes still in the search afterwards.
        """
        self.forgotten.update(genomes)
