"""Figures across seeds and episodes: the mean and standard deviation as the thesis computes them (eq. 4.1,
4.2), 95% confidence intervals of a mean and of the difference of two means (the bootstrap), and the exact
intervals of rates: a share of episodes (Clopper-Pearson's binomial interval), a difference of two shares
(Newcombe's, from Wilson's score intervals) and events over an exposure such as kilometres (Garwood's Poisson
interval).

A share of zero or few events has an interval of its own: 0 collisions in 150 drives is [0, 2.4%], where a
bootstrap over the episodes, which resamples only zeros, gives [0, 0]."""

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


def binomial_ci95(successes: int, trials: int) -> tuple[float, float]:
    """Clopper-Pearson's exact 95% interval of a share: ``successes`` of ``trials`` (never narrower than 95%)."""
    from scipy.stats import beta

    k, n = _count(successes, trials)
    low = 0.0 if k == 0 else float(beta.ppf(0.025, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(0.975, k + 1, n - k))
    return low, high


def wilson_ci95(successes: int, trials: int) -> tuple[float, float]:
    """Wilson's score 95% interval of a share: ``successes`` of ``trials``."""
    k, n = _count(successes, trials)
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return (0.0 if k == 0 else float(centre - half)), (1.0 if k == n else float(centre + half))


def share_difference_ci95(a: tuple[int, int], b: tuple[int, int]) -> tuple[float, float]:
    """95% interval of the difference of two independent shares, b's less a's, each given as (successes, trials):
    Newcombe's hybrid score interval (his method 10), built from the two Wilson intervals."""
    (ka, na), (kb, nb) = _count(*a), _count(*b)
    pa, pb = ka / na, kb / nb
    la, ua = wilson_ci95(ka, na)
    lb, ub = wilson_ci95(kb, nb)
    d = pb - pa
    low = d - float(np.sqrt((pb - lb) ** 2 + (ua - pa) ** 2))
    high = d + float(np.sqrt((ub - pb) ** 2 + (pa - la) ** 2))
    return max(-1.0, low), min(1.0, high)


def poisson_ci95(count: int, exposure: float) -> tuple[float, float]:
    """Garwood's exact 95% interval of a Poisson rate: ``count`` events over ``exposure`` (kilometres, hours)."""
    from scipy.stats import chi2

    if isinstance(count, bool) or int(count) != count or count < 0:
        raise ValueError(f"a count of events is a whole number of at least 0, not {count!r}")
    if not exposure > 0:
        raise ValueError(f"an exposure is positive, not {exposure!r}")
    low = 0.0 if count == 0 else float(chi2.ppf(0.025, 2 * count)) / 2
    high = float(chi2.ppf(0.975, 2 * count + 2)) / 2
    return low / exposure, high / exposure


def _count(successes: int, trials: int) -> tuple[int, int]:
    """``(successes, trials)`` as whole numbers, ``0 <= successes <= trials`` and at least one trial."""
    k, n = int(round(successes)), int(trials)
    if n < 1 or not 0 <= k <= n or abs(k - successes) > 1e-6:
        raise ValueError(f"a share needs 0 <= successes <= trials and a trial, not {successes!r} of {trials!r}")
    return k, n
