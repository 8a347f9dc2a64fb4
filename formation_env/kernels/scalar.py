"""Scalar helpers for numba kernels that agree with CPython bit for bit.

CPython's ``math.hypot`` and ``math.dist`` do not call the C library's
``hypot``: they scale by a power of two, square exactly, sum with
compensation and correct the square root once (``vector_norm`` in CPython's
``mathmodule.c``, Python 3.11 and later). numba's ``math.hypot`` calls the C
library and differs in the last bit for about one input in 200. :func:`hypot`
here follows CPython's steps, with the exact product from Dekker's splitting
(which gives the same low part as the fused multiply-add CPython uses: both
are the exact rounding error of the product). Plain arithmetic, ``math.sqrt``,
``atan2``, ``sin``, ``cos`` and ``exp`` already agree between numba and CPython.
The agreement is tested for magnitudes from 1e-300 to 1e300 (and zero); with
subnormal inputs (below about 1e-308) the last bit may differ, which no
length in metres here comes near.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = ["hypot", "remainder", "wrap"]

_SPLIT = 134217729.0  # 2**27 + 1: Veltkamp's splitting constant for float64
_DBL_MIN = 2.2250738585072014e-308  # 2**-1022
_TWO_M1023 = _DBL_MIN / 2.0
_TWO_M1024 = _DBL_MIN / 4.0
_TWO_PI = 2.0 * math.pi


@njit(cache=True, inline="always")
def _exact_product(a: float, b: float) -> tuple[float, float]:
    """``(p, e)`` with ``p = fl(a b)`` and ``a b = p + e`` exactly (no overflow here)."""
    p = a * b
    c = _SPLIT * a
    a_hi = c - (c - a)
    a_lo = a - a_hi
    c = _SPLIT * b
    b_hi = c - (c - b)
    b_lo = b - b_hi
    e = ((a_hi * b_hi - p) + a_hi * b_lo + a_lo * b_hi) + a_lo * b_lo
    return p, e


@njit(cache=True)
def _norm2(x: float, y: float, largest: float) -> float:
    """CPython's ``vector_norm`` of the finite non-negative ``x``, ``y`` (``largest`` > 0)."""
    # frexp's exponent, worked out by hand below 2**-1021: numba's frexp is not
    # exact for subnormal numbers.
    if largest < _TWO_M1024:  # exponent < -1023: scale up first, as CPython does
        return _DBL_MIN * _norm2(x / _DBL_MIN, y / _DBL_MIN, largest / _DBL_MIN)
    if largest < _TWO_M1023:
        exponent = -1023
    elif largest < _DBL_MIN:
        exponent = -1022
    else:
        exponent = math.frexp(largest)[1]
    scale = math.ldexp(1.0, -exponent)
    total = 1.0
    frac1 = 0.0
    frac2 = 0.0
    for value in (x, y):
        v = value * scale
        hi, lo = _exact_product(v, v)
        s = total + hi
        frac2 += (total - s) + hi
        total = s
        frac1 += lo
    h = math.sqrt(total - 1.0 + (frac1 + frac2))
    hi, lo = _exact_product(-h, h)
    s = total + hi
    frac2 += (total - s) + hi
    total = s
    frac1 += lo
    residue = total - 1.0 + (frac1 + frac2)
    h += residue / (2.0 * h)
    return h / scale


@njit(cache=True)
def hypot(x: float, y: float) -> float:
    """``math.hypot(x, y)`` exactly as CPython computes it."""
    ax = abs(x)
    ay = abs(y)
    if math.isinf(ax) or math.isinf(ay):
        return math.inf
    if math.isnan(ax) or math.isnan(ay):
        return math.nan
    largest = ax if ax > ay else ay
    if largest == 0.0:
        return 0.0
    if ax == 0.0 or ay == 0.0:
        return largest
    return _norm2(ax, ay, largest)


@njit(cache=True)
def wrap(angle: float) -> float:
    """:func:`formation_env.world.angles.wrap`: an angle in rad to (-pi, pi]."""
    return math.pi - (math.pi - angle) % _TWO_PI


@njit(cache=True)
def remainder(x: float, y: float) -> float:
    """``math.remainder(x, y)`` for finite ``x`` and ``y != 0``, as CPython computes it.

    IEEE 754 remainder: ``x - n y`` with ``n`` the integer nearest ``x / y``,
    ties to even; ``fmod`` is exact, so every step here is.
    """
    ax = abs(x)
    ay = abs(y)
    m: float = np.fmod(ax, ay)
    c = ay - m
    if m < c:
        r = m
    elif m > c:
        r = -c
    else:  # halfway between two multiples of y: choose the even one
        r = m - 2.0 * float(np.fmod(0.5 * (ax - m), ay))
    return math.copysign(1.0, x) * r
