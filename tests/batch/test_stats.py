"""Welch's t-test of `navtactic compare` against known values of Student's t distribution."""

from __future__ import annotations

import pytest

from navtactic.batch.compare import incomplete_beta, welch


def test_welch_matches_known_p_values():
    t, p = welch([1, 2, 3, 4, 5], [3, 4, 5, 6, 7])
    assert t == pytest.approx(2.0) and p == pytest.approx(0.080516, abs=1e-5)  # t = 2, df = 8
    t, p = welch([1, 2, 3, 4, 5], [1, 2, 3, 4, 5])
    assert t == 0 and p == pytest.approx(1.0)
    assert welch([1.0], [2.0, 3.0]) == (None, None)
    assert welch([1.0, 1.0], [2.0, 2.0])[1] == 0.0 and welch([1.0, 1.0], [1.0, 1.0])[1] == 1.0


def test_t_distribution_tails():
    # df = 1 is the Cauchy distribution: P(|T| > 1) = 0.5; a large df is the normal: P(|Z| > 1.96) = 0.05
    assert incomplete_beta(0.5, 0.5, 1 / 2) == pytest.approx(0.5)
    df, t = 1e6, 1.959964
    assert incomplete_beta(df / 2, 0.5, df / (df + t * t)) == pytest.approx(0.05, abs=1e-4)
    df, t = 4, 2.776445  # the 97.5% quantile of t with 4 degrees of freedom
    assert incomplete_beta(df / 2, 0.5, df / (df + t * t)) == pytest.approx(0.05, abs=1e-5)
