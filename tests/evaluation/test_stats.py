from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from formation_env.errors import ScenarioError
from formation_env.evaluation import mean_ci, welch
from formation_env.evaluation.stats import finite

floats = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False, allow_infinity=False)
samples = st.lists(floats, min_size=2, max_size=30)


def test_mean_ci_by_hand() -> None:
    # mean 2, s = 1, n = 3, t(0.975, 2) = 4.302652729911275
    mean, low, high = mean_ci([1.0, 2.0, 3.0])
    half = 4.302652729911275 / math.sqrt(3)
    assert mean == 2.0
    assert low == pytest.approx(2.0 - half)
    assert high == pytest.approx(2.0 + half)


def test_mean_ci_confidence_and_nan() -> None:
    # n = 4 after dropping the NaN and None: 2, 4, 6, 8; s = sqrt(20/3); t(0.95, 3) = 2.3533634
    mean, low, high = mean_ci([2.0, math.nan, 4.0, None, 6.0, 8.0], confidence=0.9)
    half = 2.353363434801823 * math.sqrt(20 / 3) / 2
    assert (mean, low, high) == pytest.approx((5.0, 5.0 - half, 5.0 + half))


def test_mean_ci_small_samples() -> None:
    assert mean_ci([3.0])[0] == 3.0
    assert all(math.isnan(v) for v in mean_ci([3.0])[1:])
    assert all(math.isnan(v) for v in mean_ci([]))
    assert all(math.isnan(v) for v in mean_ci([math.nan, math.nan]))
    assert mean_ci([4.0, 4.0, 4.0]) == (4.0, 4.0, 4.0)


@pytest.mark.parametrize("confidence", [0.0, 1.0, -0.5, 1.5])
def test_mean_ci_rejects_confidence(confidence: float) -> None:
    with pytest.raises(ScenarioError) as err:
        mean_ci([1.0, 2.0], confidence=confidence)
    assert err.value.field == "confidence"
    assert f"must be strictly between 0 and 1, got {confidence!r}" in str(err.value)


def test_welch_by_hand() -> None:
    # a = 1, 2, 3 (var 1); b = 4, 5, 6 (var 1): t = -3 / sqrt(2/3) = -3.674, df = 4
    t = -3.0 / math.sqrt(2.0 / 3.0)
    expected = 2.0 * stats.t.sf(abs(t), 4.0)
    assert welch([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]) == pytest.approx(expected)
    assert expected == pytest.approx(0.021311641128756713)
    assert welch([1.0, 2.0, 3.0], [1.0, 2.0, 3.0]) == pytest.approx(1.0)


def test_welch_unequal_variances_by_hand() -> None:
    a, b = [1.0, 3.0], [0.0, 10.0, 20.0]  # var 2 (n 2) and var 100 (n 3)
    va, vb = 2.0 / 2, 100.0 / 3
    t = (2.0 - 10.0) / math.sqrt(va + vb)
    df = (va + vb) ** 2 / (va**2 / 1 + vb**2 / 2)
    assert welch(a, b) == pytest.approx(2.0 * stats.t.sf(abs(t), df))


@pytest.mark.filterwarnings("ignore:Precision loss:RuntimeWarning")
def test_welch_degenerate() -> None:
    assert math.isnan(welch([1.0], [1.0, 2.0]))
    assert math.isnan(welch([1.0, 2.0], [math.nan, 3.0]))
    assert math.isnan(welch([5.0, 5.0], [5.0, 5.0, 5.0]))
    assert welch([5.0, 5.0], [6.0, 6.0]) == 0.0
    # one side constant is still a proper test (whatever the other side's spread)
    assert welch([5.0, 5.0, 5.0], [4.0, 5.0, 4.5]) == pytest.approx(
        stats.ttest_ind([5.0, 5.0, 5.0], [4.0, 5.0, 4.5], equal_var=False).pvalue
    )
    assert welch([5.0, 5.0, 5.0], [4.0, 6.0, 7.0]) == pytest.approx(
        stats.ttest_ind([5.0, 5.0, 5.0], [4.0, 6.0, 7.0], equal_var=False).pvalue
    )


@pytest.mark.filterwarnings("ignore:Precision loss:RuntimeWarning")
@settings(max_examples=60, deadline=None)
@given(samples, samples)
def test_welch_matches_scipy(a: list[float], b: list[float]) -> None:
    p = welch(a, b)
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        assert p == 0.0 if a[0] != b[0] else math.isnan(p)
        return
    expected = stats.ttest_ind(a, b, equal_var=False).pvalue
    if math.isnan(expected):
        assert math.isnan(p)
    else:
        assert p == pytest.approx(expected)
        assert 0.0 <= p <= 1.0


@settings(max_examples=60, deadline=None)
@given(samples, st.sampled_from([0.8, 0.9, 0.95, 0.99]))
def test_mean_ci_matches_scipy(values: list[float], confidence: float) -> None:
    mean, low, high = mean_ci(values, confidence)
    assert mean == pytest.approx(np.mean(values))
    sem = stats.sem(values)
    if sem == 0:
        assert low == pytest.approx(mean) and high == pytest.approx(mean)
        return
    lo, hi = stats.t.interval(confidence, len(values) - 1, loc=np.mean(values), scale=sem)
    assert (low, high) == pytest.approx((lo, hi), rel=1e-9, abs=1e-9)
    assert low <= mean <= high


def test_welch_nearly_equal_samples_answer_quietly() -> None:
    # scipy warns of precision loss here; welch silences that warning (and only inside)
    a, b = [1.0, 1.0, 1.0 + 1e-15], [1.0, 1.0 + 1e-15, 1.0]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert welch(a, b) == pytest.approx(1.0)
        with pytest.raises(RuntimeWarning, match="Precision loss"):
            stats.ttest_ind(a, b, equal_var=False)


def test_finite_drops_nan_and_none() -> None:
    kept = finite([1, None, math.nan, -2.5, 0.0])
    assert kept.dtype == np.float64 and kept.tolist() == [1.0, -2.5, 0.0]
    assert finite([]).shape == (0,)
