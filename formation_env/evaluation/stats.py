"""Statistics of the evaluation: confidence intervals and Welch's t-test (thesis Section 5.2).

Both functions take plain sequences of floats and drop NaNs first, so a
metric that is undefined for some episodes (say, an error mean of a robot that
never followed) still summarises over the others.

They compute what ``scipy.stats.t.ppf`` and ``scipy.stats.ttest_ind(...,
equal_var=False)`` compute, with the same floating-point operations in the
same order (so the same bits), from :mod:`scipy.special`'s Student t
functions: importing :mod:`scipy.stats` costs about a second per process, more
than the whole summary of an experiment.

>>> mean, low, high = mean_ci([1.0, 2.0, 3.0])
>>> mean, round(low, 4), round(high, 4)
(2.0, -0.4841, 4.4841)
>>> round(welch([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]), 4)
0.0213
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from scipy import special as _special

from formation_env.errors import ScenarioError

__all__ = ["finite", "mean_ci", "welch"]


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
    quantile = float(_special.stdtrit(n - 1, 0.5 + confidence / 2.0))  # t.ppf(q, n - 1)
    half = quantile * float(sample.std(ddof=1)) / n**0.5
    return mean, mean - half, mean + half


def welch(a: Iterable[float | None], b: Iterable[float | None]) -> float:
    """Two-tailed p-value of Welch's t-test (unequal variances) between ``a`` and ``b``.

    NaNs and ``None`` are dropped first. The rule for degenerate samples:

    * either side has fewer than 2 values: NaN (no test possible);
    * both sides have zero variance and equal means: NaN (nothing to tell apart);
    * both sides have zero variance and different means: 0.0 (certainly different);
    * otherwise what :func:`scipy.stats.ttest_ind` with ``equal_var=False``
      gives (:func:`_welch_pvalue`).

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
    return _welch_pvalue(x, y)


def _welch_pvalue(x: np.ndarray, y: np.ndarray) -> float:
    """``scipy.stats.ttest_ind(x, y, equal_var=False).pvalue`` for 1-D float arrays.

    The steps of scipy 1.17's ``ttest_ind``, ``_var`` (``ddof=1``),
    ``_unequal_var_ttest_denom``, ``_ttest_ind_from_stats`` and
    ``_SimpleStudentT.sf`` on 0-d arrays, so the p-value is bit for bit
    scipy's (``tests/evaluation/test_stats.py`` checks it against scipy).
    """
    n1, n2 = x.shape[0], y.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        v1 = _sample_variance(x)
        v2 = _sample_variance(y)
        m1, m2 = np.mean(x, axis=0), np.mean(y, axis=0)
        vn1, vn2 = v1 / n1, v2 / n2
        df = (vn1 + vn2) ** 2 / (vn1**2 / (n1 - 1) + vn2**2 / (n2 - 1))
        df = np.where(np.isnan(df), 1.0, df)
        denom = np.sqrt(vn1 + vn2)
        t = np.divide(m1 - m2, denom)
        pvalue = 2 * _special.stdtr(np.asarray(df, dtype=t.dtype), -np.abs(t))
    return float(pvalue)


def _sample_variance(a: np.ndarray) -> np.ndarray:
    """Sample variance as scipy's ``_var(a, 0, ddof=1)``: 2nd central moment * n / (n - 1)."""
    mean = np.mean(a, axis=0, keepdims=True)
    squares = (a - mean) ** 2
    var: np.ndarray = np.mean(squares, axis=0)
    n = np.asarray(a.shape[0], dtype=a.dtype)
    var *= n / (n - 1)
    return var
