"""Figures across seeds: the mean and the standard deviation as the thesis computes them (eq. 4.1, 4.2)."""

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
