"""The numba scalar helpers agree with CPython bit for bit."""

import math

from hypothesis import given, settings
from hypothesis import strategies as st

from formation_env.kernels.scalar import hypot, remainder, wrap
from formation_env.world.angles import wrap as python_wrap

# Tiny numbers (below 1e-300) are left out: there the port is not checked to
# agree, and no length in the simulation comes near them.
finite = st.one_of(
    st.just(0.0),
    st.floats(1e-300, 1e300),
    st.floats(-1e300, -1e-300),
)


@settings(max_examples=3000, deadline=None)
@given(finite, finite)
def test_hypot_is_cpythons(x: float, y: float) -> None:
    assert hypot(x, y) == math.hypot(x, y)


@settings(max_examples=500, deadline=None)
@given(st.floats(1e-9, 1e3), st.floats(1e-3, 1e3))
def test_hypot_of_moderate_values_is_cpythons(x: float, scale: float) -> None:
    assert hypot(x, x * scale) == math.hypot(x, x * scale)


def test_hypot_special_values() -> None:
    assert hypot(math.inf, math.nan) == math.inf
    assert math.isnan(hypot(math.nan, 1.0))
    assert hypot(-0.0, 0.0) == 0.0
    assert hypot(0.0, -2.5) == 2.5


@settings(max_examples=2000, deadline=None)
@given(st.floats(-1e4, 1e4))
def test_wrap_is_the_python_wrap(angle: float) -> None:
    assert wrap(angle) == python_wrap(angle)


@settings(max_examples=3000, deadline=None)
@given(st.floats(-1e6, 1e6), st.sampled_from([math.tau, 1.0, 0.5, 3.0, 1e-3]))
def test_remainder_is_cpythons(x: float, y: float) -> None:
    assert remainder(x, y) == math.remainder(x, y)


def test_remainder_ties_go_to_even() -> None:
    for x in (0.5, 1.5, 2.5, -2.5, 7.5):
        assert remainder(x, 1.0) == math.remainder(x, 1.0)
