"""Random streams that depend only on (seed, episode index).

Episode ``k`` of any tree draws from the stream of ``(seed, k)``, so a tree's score never
depends on which other trees were scored before it, in which order, or in which process.
The generator is SplitMix64: tiny, fast, and the same bit for bit in Python and in
compiled code, which implements the same functions. The GP draws from one stream too
(seeded from the run seed), so its whole state is one 64-bit number.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TypeVar

T = TypeVar("T")

MASK64 = (1 << 64) - 1
GOLDEN_GAMMA = 0x9E3779B97F4A7C15
_TO_UNIT = 2.0**-53
MAX_SEED = (1 << 63) - 1


def mix64(value: int) -> int:
    """The SplitMix64 finaliser: a bijection on 64-bit integers."""
    z = value & MASK64
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK64
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK64
    return z ^ (z >> 31)


def stream_state(seed: int, episode: int) -> int:
    """The initial state of the stream of ``(seed, episode)``."""
    return mix64(mix64(seed) ^ (episode & MASK64))


class RandomStream:
    """Uniform draws in [0, 1) from one SplitMix64 sequence."""

    __slots__ = ("state",)

    def __init__(self, state: int) -> None:
        self.state = state & MASK64

    @classmethod
    def for_episode(cls, seed: int, episode: int) -> RandomStream:
        return cls(stream_state(seed, episode))

    def next_u64(self) -> int:
        self.state = (self.state + GOLDEN_GAMMA) & MASK64
        return mix64(self.state)

    def random(self) -> float:
        return (self.next_u64() >> 11) * _TO_UNIT

    def uniform(self, low: float, high: float) -> float:
        return low + (high - low) * self.random()

    def below(self, n: int) -> int:
        """A whole number in [0, n): the high word of a 64 x 64-bit product (n < 2**32)."""
        return (self.next_u64() * n) >> 64

    def choice(self, items: Sequence[T]) -> T:
        return items[self.below(len(items))]

    def shuffle(self, items: list[T]) -> None:
        """Fisher-Yates, from the last position down."""
        for position in range(len(items) - 1, 0, -1):
            other = self.below(position + 1)
            items[position], items[other] = items[other], items[position]

    def two_distinct(self, n: int) -> tuple[int, int]:
        """Two different whole numbers in [0, n), in the order drawn."""
        first = self.below(n)
        second = self.below(n - 1)
        return first, second + (second >= first)
