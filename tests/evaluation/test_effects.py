"""Effect sizes, equivalence tests and Holm's adjustment, against statsmodels and by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from formation_env.errors import ScenarioError
from formation_env.evaluation.stats import hedges_g, holm, mean_difference, tost, welch

multitest = pytest.importorskip("statsmodels.stats.multitest")
weightstats = pytest.importorskip("statsmodels.stats.weightstats")
meta = pytest.importorskip("statsmodels.stats.meta_analysis")

floats = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
samples = st.lists(floats, min_size=2, max_size=20).filter(lambda v: np.ptp(v) > 1e-3)
p_values = st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40)


def test_holm_by_hand() -> None:
    # sorted 0.01, 0.02, 0.04 (m = 3): 0.03, max(0.03, 0.04), max(0.04, 0.04)
    assert holm([0.04, 0.01, 0.02]) == pytest.approx([0.04, 0.03, 0.04])
    assert holm([0.5, 0.9]) == [1.0, 1.0]
    out = holm([0.01, math.nan, None, 0.04])
    assert out[0] == pytest.approx(0.02) and out[3] == pytest.approx(0.04)
    assert math.isnan(out[1]) and math.isnan(out[2])
    assert holm([]) == []


@given(p_values)
def test_holm_matches_statsmodels(ps: list[float]) -> None:
    expected = multitest.multipletests(ps, method="holm")[1]
    assert holm(ps) == pytest.approx(list(expected), abs=1e-12)


@settings(max_examples=200, deadline=None)
@given(samples, samples, st.floats(0.01, 500.0))
def test_tost_matches_statsmodels(a: list[float], b: list[float], margin: float) -> None:
    p, _, _ = weightstats.ttost_ind(np.array(b), np.array(a), -margin, margin, usevar="unequal")
    assert tost(a, b, margin) == pytest.approx(float(p), abs=1e-9)


def test_tost_shows_equivalence_only_within_the_margin() -> None:
    rng = np.random.default_rng(0)
    a, b = rng.normal(0.0, 1.0, 200), rng.normal(0.1, 1.0, 200)
    assert tost(a, b, 0.5) < 0.01  # the difference is small and well measured
    assert tost(a, b, 0.05) > 0.05  # a margin below the difference is not shown
    assert tost(a[:3], b[:3], 0.5) > 0.05  # too few trials show nothing
    assert tost([1.0, 1.0], [1.2, 1.2], 0.5) == 0.0
    assert tost([1.0, 1.0], [2.0, 2.0], 0.5) == 1.0
    assert math.isnan(tost([1.0], [2.0, 3.0], 0.5))


@pytest.mark.parametrize("margin", [0, -1.0, math.inf, math.nan, "1", True])
def test_tost_rejects_a_bad_margin(margin: object) -> None:
    with pytest.raises(ScenarioError) as err:
        tost([1.0, 2.0], [1.0, 2.0], margin)  # type: ignore[arg-type]
    assert err.value.field == "margin"


@settings(max_examples=200, deadline=None)
@given(samples, samples)
def test_mean_difference_is_the_welch_interval(a: list[float], b: list[float]) -> None:
    d, low, high = mean_difference(a, b)
    result = stats.ttest_ind(b, a, equal_var=False)
    ci = result.confidence_interval(0.95)
    assert d == pytest.approx(np.mean(b) - np.mean(a), abs=1e-9)
    assert (low, high) == pytest.approx((ci.low, ci.high), rel=1e-7, abs=1e-7)
    # zero outside the interval exactly when Welch rejects at 5% (up to rounding at the edge)
    p = welch(a, b)
    if abs(p - 0.05) > 1e-6:
        assert (low > 0 or high < 0) == (p < 0.05)


def test_mean_difference_degenerate_samples() -> None:
    assert mean_difference([1.0, 1.0], [3.0, 3.0]) == (2.0, 2.0, 2.0)
    d, low, high = mean_difference([1.0], [2.0, 3.0])
    assert d == 1.5 and math.isnan(low) and math.isnan(high)
    assert all(math.isnan(v) for v in mean_difference([], [1.0, 2.0]))


@settings(max_examples=100, deadline=None)
@given(samples, samples)
def test_hedges_g_matches_statsmodels_and_its_interval_holds_it(
    a: list[float], b: list[float]
) -> None:
    g, low, high = hedges_g(a, b)
    smd, _ = meta.effectsize_smd(np.mean(b), np.std(b, ddof=1), len(b),
                                 np.mean(a), np.std(a, ddof=1), len(a))  # fmt: skip
    assert g == pytest.approx(float(smd), rel=1e-9, abs=1e-9)
    assert low < g < high


def test_hedges_g_interval_covers_the_true_effect() -> None:
    """About 95% of intervals from normal samples hold the true standardised difference."""
    rng = np.random.default_rng(1)
    delta, n, reps = 0.8, 8, 600
    hits = 0
    for _ in range(reps):
        _, low, high = hedges_g(rng.normal(0, 1, n), rng.normal(delta, 1, n))
        hits += low <= delta <= high
    assert 0.92 <= hits / reps <= 0.98


def test_hedges_g_degenerate_samples() -> None:
    assert all(math.isnan(v) for v in hedges_g([1.0, 1.0], [2.0, 2.0]))
    assert all(math.isnan(v) for v in hedges_g([1.0], [2.0, 3.0]))
