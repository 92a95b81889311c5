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


def ranks(values: Sequence[float]) -> list[float]:
    """The rank of each value from 1, ties given the mean of the ranks they share."""
    order = sorted(range(len(values)), key=lambda i: values[i])
    result = [0.0] * len(values)
    start = 0
    while start < len(order):
        end = start
        while end + 1 < len(order) and values[order[end + 1]] == values[order[start]]:
            end += 1
        for position in range(start, end + 1):
            result[order[position]] = (start + end) / 2 + 1
        start = end + 1
    return result


def rank_correlation(a: Sequence[float], b: Sequence[float]) -> float:
    """Spearman's rank correlation of two paired samples (Pearson's of their tied ranks);
    0 when either is constant."""
    if len(a) != len(b) or len(a) < 2:
        raise ValueError("a rank correlation needs two samples of the same length, at least 2")
    ra, rb = ranks(a), ranks(b)
    mean = (len(a) + 1) / 2
    da = [r - mean for r in ra]
    db = [r - mean for r in rb]
    spread = math.sqrt(math.fsum(x * x for x in da) * math.fsum(y * y for y in db))
    return 0.0 if spread == 0 else math.fsum(x * y for x, y in zip(da, db, strict=True)) / spread
