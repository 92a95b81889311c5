"""What a run remembers of the genomes that left its search for good: that they were scored.

A search refuses offspring it has scored before, so it must know every genome it ever
scored: some millions in a long run. A genome's whole entry (its tuple of tokens, its
count, sum and sum of squares) takes about 350 bytes; its fingerprint, a 60-bit number
computed from its tokens, takes 8 in :class:`Fingerprints`. The fingerprint is the same in
every process (Python's own hash of a string is not), so a run forgets, resumes and
refuses alike anywhere. Two genomes would share one with a chance of about one in a
million in a run of fifty million episodes; then one novel genome would be refused as if
scored, in every process alike.
"""

from __future__ import annotations

import hashlib
import heapq
from array import array
from bisect import bisect_left
from collections.abc import Iterable

from evobt.genome.tokens import Tree

RECENT = 100_000
"""Fingerprints kept in a plain set before they are merged into the sorted array."""
SIEVE_BITS = 1 << 26
"""Bits of the sieve that answers most questions about genomes never scored (8 MB)."""


def fingerprint(genome: Tree) -> int:
    """A 60-bit number of a genome, the same in every process."""
    return int.from_bytes(hashlib.blake2b(" ".join(genome).encode(), digest_size=8).digest(), "little") >> 4


class Fingerprints:
    """The genomes a run forgot, as fingerprints in 8 bytes each: a sorted array, and the few
    added since it was last merged (a set, for quick additions).

    Most genomes a search asks about were never scored, and finding a fingerprint costs a
    hash and a search of the array. So a sieve (a Bloom filter keyed by Python's own hash
    of the genome, rebuilt in each process) answers those at once: a genome whose bits are
    not all set was never added. The sieve is never wrong about that; the fingerprint
    decides the rest."""

    __slots__ = ("_recent", "_sieve", "_sorted")

    def __init__(self) -> None:
        self._sorted = array("Q")
        self._recent: set[int] = set()
        self._sieve = bytearray()  # made on the first addition: most runs never forget

    def add(self, genome: Tree) -> None:
        if not self._sieve:
            self._sieve = bytearray(SIEVE_BITS // 8)
        quick = hash(genome)
        for bit in (quick & (SIEVE_BITS - 1), (quick >> 32) & (SIEVE_BITS - 1)):
            self._sieve[bit >> 3] |= 1 << (bit & 7)
        self._recent.add(fingerprint(genome))  # a genome is forgotten once, so its value is new
        if len(self._recent) >= RECENT:
            self._merge()

    def update(self, genomes: Iterable[Tree]) -> None:
        for genome in genomes:
            self.add(genome)

    def holds(self, genome: Tree) -> bool:
        """Whether ``genome`` was added (or shares a fingerprint with one that was)."""
        sieve = self._sieve
        if not sieve:
            return False
        quick = hash(genome)
        for bit in (quick & (SIEVE_BITS - 1), (quick >> 32) & (SIEVE_BITS - 1)):
            if not sieve[bit >> 3] & (1 << (bit & 7)):
                return False
        value = fingerprint(genome)
        return value in self._recent or self._in_sorted(value)

    def _in_sorted(self, value: int) -> bool:
        numbers = self._sorted
        index = bisect_left(numbers, value)
        return index < len(numbers) and numbers[index] == value

    def _merge(self) -> None:
        merged = array("Q")
        merged.extend(heapq.merge(self._sorted, sorted(self._recent)))
        self._sorted, self._recent = merged, set()

    def __len__(self) -> int:
        """How many were added (a genome added twice may count twice)."""
        return len(self._sorted) + len(self._recent)

    def __bool__(self) -> bool:
        return bool(self._sorted) or bool(self._recent)
