"""Statistics of the evaluation: confidence intervals and Welch's t-test (thesis Section 5.2).

Both functions take plain sequences of floats and drop NaNs first, so a
metric that is undefined for some episodes (say, an error mean of a robot that
never followed) still summarises over the others.

>>> mean, low, high = mean_ci([1.0, 2.0, 3.0])
>>> mean, round(low, 4), round(high, 4)
(2.0, -0.4841, 4.4841)
>>> round(welch([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]), 4)
0.0213
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from typing import Any

import numpy as np

from formation_env.errors import ScenarioError

__all__ = ["finite", "mean_ci", "welch"]


def _scipy_stats() -> Any:
    """:mod:`scipy.stats`, imported on first use: it costs about a second per process."""
    from scipy import stats

    return stats


def finite(values: Iterable[float | None]) -> np.ndarray:
    """The values as a float array without NaNs (``None`` counts as NaN)."""
    array = np.array([math.nan if v is None else float(v) for v in values], dtype=float)
    kept: np.ndarray = array[~np.isnan(array)]
    return kept


def mean_ci(values: Iterable[float | None], confidence: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student t confidence interval of ``values``.

    The interval is ``mean ± t(1 - (1 - confidence) / 2, n - 1) * s / sqrt(n)``
    with ``s`` the sample standard deviation (``ddof=1``).

    Args:
        values: The sample; NaNs and ``None`` are dropped.
        confidence: Coverage of the interval, strictly between 0 and 1.

    Returns:
        ``(mean, low, high)``; ``(nan, nan, nan)`` for an empty sample and
        ``(mean, nan, nan)`` for a single value.

    Raises:
        ScenarioError: ``confidence`` is not strictly between 0 and 1.
    """
    if not 0.0 < confidence < 1.0:
        raise ScenarioError("confidence", f"must be strictly between 0 and 1, got {confidence!r}")
    sample = finite(values)
    n = sample.size
    if n == 0:
        return math.nan, math.nan, math.nan
    mean = float(sample.mean())
    if n < 2:
        return mean, math.nan, math.nan
    quantile = float(_scipy_stats().t.ppf(0.5 + confidence / 2.0, n - 1))
    half = quantile * float(sample.std(ddof=1)) / n**0.5
    return mean, mean - half, mean + half


def welch(a: Iterable[float | None], b: Iterable[float | None]) -> float:
    """Two-tailed p-value of Welch's t-test (unequal variances) between ``a`` and ``b``.

    NaNs and ``None`` are dropped first. The rule for degenerate samples:

    * either side has fewer than 2 values: NaN (no test possible);
    * both sides have zero variance and equal means: NaN (nothing to tell apart);
    * both sides have zero variance and different means: 0.0 (certainly different);
    * otherwise :func:`scipy.stats.ttest_ind` with ``equal_var=False``.

    Args:
        a: One sample.
        b: The other sample.

    Returns:
        The p-value, in ``[0, 1]`` or NaN.
    """
    x, y = finite(a), finite(b)
    if x.size < 2 or y.size < 2:
        return math.nan
    if np.ptp(x) == 0.0 and np.ptp(y) == 0.0:
        return math.nan if x[0] == y[0] else 0.0
    with warnings.catch_warnings():
        # Nearly equal samples: scipy warns of precision loss and still answers
        # (a p-value near 1), which is the right reading for the report.
        warnings.simplefilter("ignore", RuntimeWarning)
        return float(_scipy_stats().ttest_ind(x, y, equal_var=False).pvalue)
