"""Random streams that depend only on (seed, episode index).

Episode ``k`` of any tree draws from the stream of ``(seed, k)``, so a tree's score never
depends on which other trees were scored before it, in which order, or in which process.
The generator is SplitMix64: tiny, fast, and the same bit for bit in Python and in the
compiled evaluator, which implements the same three functions.
"""

from __future__ import annotations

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
