"""Small statistics shared by searches and results files: intervals of means and of success rates."""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence

Z95 = 1.959963984540054


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % by default).

    It stays inside [0, 1] and is exact at the ends: 0 successes give a lower bound of
    0 and ``trials`` successes an upper bound of 1.
    """
    if trials <= 0:
        return (0.0, 1.0)
    p = successes / trials
    denominator = 1 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denominator
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denominator
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return (low, high)


def mean_and_margin(values: Sequence[float], z: float = Z95) -> tuple[float, float]:
    """The mean of ``values`` and ``z`` standard errors of it (a 95 % half-width by
    default, one standard error with ``z = 1``); no margin from a single value."""
    count = len(values)
    spread = statistics.stdev(values) if count > 1 else 0.0
    return math.fsum(values) / count, z * spread / math.sqrt(count)
