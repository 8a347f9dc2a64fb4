"""Statistics of the evaluation: intervals, Welch's t-test, effect sizes, equivalence, Holm.

The thesis (Section 5.2) compares conditions with two-tailed Welch t-tests;
a referee also wants the size of each difference with its interval, an
equivalence test where "no difference" is claimed, and a correction for the
many tests of one table. Every function takes plain sequences of floats and
drops NaNs first, so a metric that is undefined for some episodes (say, an
error mean of a robot that never followed) still summarises over the others.

* :func:`mean_ci`: a mean and its Student t interval.
* :func:`welch`: the two-tailed Welch p-value.
* :func:`mean_difference`: ``mean(b) - mean(a)`` with its Welch interval.
* :func:`hedges_g`: the standardised difference, bias-corrected, with an exact
  interval (inverting the noncentral t distribution).
* :func:`tost`: Welch's two one-sided tests of equivalence within a margin.
* :func:`holm`: Holm's step-down adjustment of a family of p-values.
* :func:`detectable_effect`: the smallest standardised difference a design
  detects with a given power (the power note of a report).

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

__all__ = [
    "check_margin",
    "detectable_effect",
    "finite",
    "hedges_g",
    "holm",
    "mean_ci",
    "mean_difference",
    "tost",
    "welch",
]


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


def _welch_parts(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """``(mean(y) - mean(x), its standard error, Welch-Satterthwaite df)``."""
    va, vb = float(x.var(ddof=1)) / x.size, float(y.var(ddof=1)) / y.size
    se = math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / (x.size - 1) + vb**2 / (y.size - 1)) if se > 0 else math.inf
    return float(y.mean() - x.mean()), se, df


def mean_difference(
    a: Iterable[float | None], b: Iterable[float | None], confidence: float = 0.95
) -> tuple[float, float, float]:
    """``mean(b) - mean(a)`` and its Welch (unequal-variance) confidence interval.

    The interval is ``d ± t(1 - (1 - confidence) / 2, df) * se`` with
    ``se = sqrt(s_a²/n_a + s_b²/n_b)`` and Welch-Satterthwaite ``df``, the
    interval that matches :func:`welch`'s test (zero is outside it exactly
    when ``p < 1 - confidence``).

    Returns:
        ``(difference, low, high)``; NaN for what a sample too small (fewer
        than 2 values on a side) cannot give; with both sides constant the
        interval is the difference itself.

    Raises:
        ScenarioError: ``confidence`` is not strictly between 0 and 1.
    """
    if not 0.0 < confidence < 1.0:
        raise ScenarioError("confidence", f"must be strictly between 0 and 1, got {confidence!r}")
    x, y = finite(a), finite(b)
    if x.size == 0 or y.size == 0:
        return math.nan, math.nan, math.nan
    if x.size < 2 or y.size < 2:
        return float(y.mean() - x.mean()), math.nan, math.nan
    d, se, df = _welch_parts(x, y)
    if se == 0.0:
        return d, d, d
    half = float(_scipy_stats().t.ppf(0.5 + confidence / 2.0, df)) * se
    return d, d - half, d + half


def hedges_g(
    a: Iterable[float | None], b: Iterable[float | None], confidence: float = 0.95
) -> tuple[float, float, float]:
    """Hedges' g of ``b`` against ``a`` and its confidence interval.

    ``g = J * (mean(b) - mean(a)) / s_pooled`` with the small-sample correction
    ``J = 1 - 3 / (4 (n_a + n_b) - 9)`` (Hedges 1981). The interval inverts
    the noncentral t distribution of ``t = d / sqrt(1/n_a + 1/n_b)`` (Steiger
    and Fouladi 1997; Cumming and Finch 2001): it finds the noncentrality
    parameters whose distribution puts ``t`` at the ``1 - alpha/2`` and
    ``alpha/2`` quantiles, then scales them back and applies ``J``. It is
    exact for normal samples of equal variance; with unequal variances read
    it with :func:`mean_difference`'s interval beside it.

    Returns:
        ``(g, low, high)``; NaN where a side has fewer than 2 values or both
        sides are constant (no scale to standardise by).

    Raises:
        ScenarioError: ``confidence`` is not strictly between 0 and 1.
    """
    if not 0.0 < confidence < 1.0:
        raise ScenarioError("confidence", f"must be strictly between 0 and 1, got {confidence!r}")
    x, y = finite(a), finite(b)
    if x.size < 2 or y.size < 2:
        return math.nan, math.nan, math.nan
    df = x.size + y.size - 2
    pooled = math.sqrt(
        ((x.size - 1) * float(x.var(ddof=1)) + (y.size - 1) * float(y.var(ddof=1))) / df
    )
    if pooled == 0.0:
        return math.nan, math.nan, math.nan
    d = float(y.mean() - x.mean()) / pooled
    j = 1.0 - 3.0 / (4.0 * (x.size + y.size) - 9.0)
    scale = math.sqrt(1.0 / x.size + 1.0 / y.size)
    t = d / scale
    stats = _scipy_stats()
    from scipy.optimize import brentq

    alpha = 1.0 - confidence

    def ncp_where(quantile: float) -> float:
        # nct.cdf(t, df, ncp) falls from 1 to 0 as ncp grows: bracket and solve.
        def f(ncp: float) -> float:
            return float(stats.nct.cdf(t, df, ncp)) - quantile

        # Widen the bracket step by step: far out in the tails scipy's nct
        # can return NaN, and a tight bracket needs no tail at all.
        width = 1.0
        while not (f(t - width) > 0.0 > f(t + width)):
            width *= 2.0
            if width > 1e3:
                return math.nan
        return float(brentq(f, t - width, t + width, xtol=1e-10))

    low, high = ncp_where(1.0 - alpha / 2.0), ncp_where(alpha / 2.0)
    return j * d, j * low * scale, j * high * scale


def check_margin(margin: object) -> None:
    """Raise :class:`ScenarioError` (field ``margin``) unless it is a positive finite number."""
    if isinstance(margin, bool) or not isinstance(margin, int | float):
        raise ScenarioError("margin", f"expected a number, got {margin!r}")
    if not (math.isfinite(margin) and margin > 0):
        raise ScenarioError("margin", f"must be a positive finite number, got {margin!r}")


def tost(a: Iterable[float | None], b: Iterable[float | None], margin: float) -> float:
    """p-value of Welch's two one-sided tests that ``mean(b) - mean(a)`` is within ``margin``.

    The larger of the one-sided p-values of ``H0: difference <= -margin`` and
    ``H0: difference >= margin`` (Schuirmann 1987), each a Welch t-test; below
    ``alpha`` it shows equivalence at level ``alpha`` (the ``1 - 2 alpha``
    interval of :func:`mean_difference` lies inside the margins). It equals
    statsmodels' ``ttost_ind(b, a, -margin, margin, usevar="unequal")``.

    Args:
        a: The reference sample.
        b: The other sample.
        margin: The largest difference that counts as none, in the metric's
            unit (> 0).

    Returns:
        The p-value in ``[0, 1]``; NaN when a side has fewer than 2 values.
        Both sides constant: 0.0 when the difference is inside the margins,
        else 1.0.

    Raises:
        ScenarioError: ``margin`` is not a positive finite number.
    """
    check_margin(margin)
    x, y = finite(a), finite(b)
    if x.size < 2 or y.size < 2:
        return math.nan
    d, se, df = _welch_parts(x, y)
    if se == 0.0:
        return 0.0 if abs(d) < margin else 1.0
    t = _scipy_stats().t
    p_low = float(t.sf((d + margin) / se, df))  # H0: d <= -margin
    p_high = float(t.cdf((d - margin) / se, df))  # H0: d >= margin
    return max(p_low, p_high)


def holm(p_values: Iterable[float | None]) -> list[float]:
    """Holm's step-down adjusted p-values (Holm 1979), in the order given.

    Sorted ascending, the k-th smallest of m p-values becomes
    ``max over j <= k of min(1, (m - j + 1) p_(j))``; rejecting where the
    adjusted value is below ``alpha`` controls the family-wise error rate at
    ``alpha``. NaNs (tests that could not be run) stay NaN and do not count in
    ``m``. Equals statsmodels' ``multipletests(p, method="holm")[1]``.
    """
    values = [math.nan if p is None else float(p) for p in p_values]
    kept = sorted((p, i) for i, p in enumerate(values) if not math.isnan(p))
    m = len(kept)
    out = [math.nan] * len(values)
    running = 0.0
    for rank, (p, i) in enumerate(kept):
        running = max(running, min(1.0, (m - rank) * p))
        out[i] = running
    return out


def detectable_effect(n_a: int, n_b: int, alpha: float = 0.05, power: float = 0.8) -> float:
    """The smallest standardised difference a two-sided t-test detects with ``power``.

    The difference of means in units of the (common) standard deviation at
    which the two-sided two-sample t-test at level ``alpha`` rejects with
    probability ``power``, from the noncentral t distribution with
    ``n_a + n_b - 2`` degrees of freedom. Read it against :func:`hedges_g`:
    a smaller true effect is likely to come out ``inconclusive``.

    Returns:
        The effect size (> 0); NaN when a side has fewer than 2 trials, or
        where scipy's noncentral t cannot be evaluated (2-3 trials a side at
        a tiny ``alpha``).

    Raises:
        ScenarioError: ``alpha`` or ``power`` not strictly between 0 and 1.
    """
    for name, value in (("alpha", alpha), ("power", power)):
        if not 0.0 < value < 1.0:
            raise ScenarioError(name, f"must be strictly between 0 and 1, got {value!r}")
    if n_a < 2 or n_b < 2:
        return math.nan
    stats = _scipy_stats()
    from scipy.optimize import brentq

    df = n_a + n_b - 2
    scale = math.sqrt(1.0 / n_a + 1.0 / n_b)
    critical = float(stats.t.ppf(1.0 - alpha / 2.0, df))

    def shortfall(effect: float) -> float:
        ncp = effect / scale
        reach = float(stats.nct.sf(critical, df, ncp) + stats.nct.cdf(-critical, df, ncp))
        return reach - power

    high = 1.0
    while shortfall(high) < 0.0 and high < 1e3:
        high *= 2.0
    try:
        return float(brentq(shortfall, 0.0, high, xtol=1e-10))
    except ValueError:  # scipy's nct gives NaN far in its tails (tiny samples, tiny alpha)
        return math.nan
