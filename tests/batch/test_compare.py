"""Welch's t-test of `navtactic compare` against known values of Student's t distribution."""

from __future__ import annotations

import pytest

from navtactic.batch.compare import welch


def test_welch_matches_known_p_values():
    t, p = welch([1, 2, 3, 4, 5], [3, 4, 5, 6, 7])
    assert t == pytest.approx(2.0) and p == pytest.approx(0.080516, abs=1e-5)  # t = 2, df = 8
    t, p = welch([1, 2, 3, 4, 5], [1, 2, 3, 4, 5])
    assert t == 0 and p == pytest.approx(1.0)
    assert welch([1.0], [2.0, 3.0]) == (None, None)
    assert welch([1.0, 1.0], [2.0, 2.0])[1] == 0.0 and welch([1.0, 1.0], [1.0, 1.0])[1] == 1.0


def test_welch_degrees_of_freedom_with_unequal_variances():
    """Welch-Satterthwaite's degrees of freedom: the p-value of scipy's unequal-variance t-test."""
    from scipy.stats import ttest_ind

    a, b = [0.91, 0.93, 0.95], [0.70, 0.85, 0.99, 0.60, 0.95]
    t, p = welch(a, b)
    reference = ttest_ind(b, a, equal_var=False)
    assert t == pytest.approx(reference.statistic) and p == pytest.approx(reference.pvalue, rel=1e-9)
