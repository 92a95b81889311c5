"""The Wilson interval used for every success rate evobt reports, and the margin of a mean."""

import pytest

from evobt.stats import Z95, mean_and_margin, wilson_interval


def test_wilson_interval_matches_the_textbook_value() -> None:
    low, high = wilson_interval(19, 20)
    assert low == pytest.approx(0.7639, abs=1e-4) and high == pytest.approx(0.9911, abs=1e-4)


def test_wilson_interval_is_exact_at_the_ends() -> None:
    assert wilson_interval(0, 50)[0] == 0.0
    assert wilson_interval(50, 50)[1] == 1.0
    assert 0.0 < wilson_interval(0, 50)[1] < 0.1


def test_wilson_interval_contains_the_rate_and_narrows_with_trials() -> None:
    for successes, trials in [(3, 10), (30, 100), (300, 1000)]:
        low, high = wilson_interval(successes, trials)
        assert low <= successes / trials <= high
    wide, narrow = wilson_interval(3, 10), wilson_interval(300, 1000)
    assert narrow[1] - narrow[0] < wide[1] - wide[0]


def test_mean_and_margin_is_the_mean_and_z_standard_errors() -> None:
    mean, margin = mean_and_margin([1.0, 2.0, 3.0, 4.0])
    assert mean == 2.5 and margin == pytest.approx(Z95 * 1.2909944487358056 / 2)
    assert mean_and_margin([1.0, 2.0, 3.0, 4.0], z=1.0)[1] == pytest.approx(1.2909944487358056 / 2)
    assert mean_and_margin([7.0]) == (7.0, 0.0)
