"""The exact and score intervals of rates, against the values their papers print and the issue's own example."""

from __future__ import annotations

import pytest

from navtactic.stats import binomial_ci95, poisson_ci95, share_difference_ci95, wilson_ci95


@pytest.mark.parametrize(
    "k, n, wilson",
    # Newcombe (1998), Two-sided confidence intervals for the single proportion, Table I, method 3 (Wilson's score)
    [(81, 263, (0.2553, 0.3662)), (15, 148, (0.0624, 0.1605)), (0, 20, (0.0, 0.1611)), (1, 29, (0.0061, 0.1718))],
)
def test_wilson_intervals_are_the_papers(k, n, wilson):
    assert wilson_ci95(k, n) == pytest.approx(wilson, abs=5e-5)


def test_clopper_pearson_is_exact_and_holds_zero_events():
    low, high = binomial_ci95(0, 150)  # 0 collisions in 150 SUMO drives: up to 2.4%, not [0, 0]
    assert low == 0.0 and high == pytest.approx(1 - 0.025 ** (1 / 150), rel=1e-9) and 0.024 < high < 0.0245
    assert binomial_ci95(20, 20) == (pytest.approx(0.025 ** (1 / 20), rel=1e-9), 1.0)
    low, high = binomial_ci95(15, 148)  # wider than Wilson's, around the share
    assert low < 0.0624 and high > 0.1605 and low < 15 / 148 < high
    with pytest.raises(ValueError):
        binomial_ci95(3, 2)


@pytest.mark.parametrize(
    "a, b, interval",
    # Newcombe (1998), Interval estimation for the difference between independent proportions, Table II, method 10
    [
        ((48, 80), (56, 70), (0.0524, 0.3339)),
        ((3, 10), (9, 10), (0.1705, 0.8090)),
        ((2, 7), (6, 7), (0.0582, 0.8062)),
        ((0, 29), (5, 56), (-0.0381, 0.1926)),
    ],
)
def test_the_difference_of_two_shares_is_newcombes(a, b, interval):
    low, high = share_difference_ci95(a, b)
    assert (low, high) == pytest.approx(interval, abs=5e-5)
    assert share_difference_ci95(b, a) == pytest.approx((-high, -low), abs=1e-12)  # the other way: negated


def test_garwoods_poisson_interval():
    assert poisson_ci95(0, 1.0) == (0.0, pytest.approx(3.6889, abs=5e-5))  # no event: up to 3.69 over the exposure
    assert poisson_ci95(10, 2.0) == pytest.approx((4.7954 / 2, 18.3904 / 2), abs=5e-5)
    with pytest.raises(ValueError):
        poisson_ci95(1, 0.0)
