"""Figures across seeds and episodes: the mean and standard deviation as the thesis computes them (eq. 4.1,
4.2), and 95% confidence intervals of a mean and of the difference of two means."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np


def mean_std(values: Sequence[float]) -> tuple[float, float]:
    """Arithmetic mean and population standard deviation (1/n, thesis eq. 4.2) of ``values``."""
    if not len(values):
        raise ValueError("mean_std of no values")
    x = np.asarray(values, dtype=np.float64)
    return float(x.mean()), float(x.std())


def format_mean_std(values: Sequence[float], scale: float = 100.0, digits: int = 2, unit: str = "%") -> str:
    """``mean<unit> ± std`` of ``values`` times ``scale`` (shares in percent by default)."""
    mean, std = mean_std(values)
    return f"{scale * mean:.{digits}f}{unit} ± {scale * std:.{digits}f}"


def ci95(values: Sequence[float], resamples: int = 2000, seed: int = 0) -> tuple[float, float]:
    """95% confidence interval of the mean of ``values``: the percentile bootstrap (resampling the values
    with replacement, a fixed seed, so the same values give the same interval), as rliable does for
    aggregate figures. One value, or all equal: the value itself, twice."""
    x = np.asarray(values, dtype=np.float64)
    if not len(x):
        raise ValueError("ci95 of no values")
    rng = np.random.default_rng(seed)
    means = x[rng.integers(len(x), size=(resamples, len(x)))].mean(axis=1)
    low, high = np.percentile(means, [2.5, 97.5])
    return float(low), float(high)


def ci95_difference(
    a: Sequence[float], b: Sequence[float], resamples: int = 2000, seed: int = 0
) -> tuple[float, float]:
    """95% confidence interval of ``mean(b) - mean(a)`` for two independent samples: the percentile bootstrap,
    each sample resampled with replacement on its own (a fixed seed, so the same values give the same interval)."""
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if not len(x) or not len(y):
        raise ValueError("ci95_difference of no values")
    rng = np.random.default_rng(seed)
    mx = x[rng.integers(len(x), size=(resamples, len(x)))].mean(axis=1)
    my = y[rng.integers(len(y), size=(resamples, len(y)))].mean(axis=1)
    low, high = np.percentile(my - mx, [2.5, 97.5])
    return float(low), float(high)
