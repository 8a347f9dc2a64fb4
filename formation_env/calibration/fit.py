"""Fit a sensor's cost tables to measured detection rates (pure numpy, no world).

The mapping is ``cost = -ln(p)``, ``p`` the per-frame detection probability:
an edge's weight ``c_d + c_f + c_p + c_m`` (all attribute weights 1) is then
``-ln`` of the probability that the sensor detects its target in a frame, and
a path's cost ``-ln`` of the probability that every link of it detects (for
``p`` near 1, ``-ln p ≈ 1 - p``, the expected fraction of frames lost). The
thesis asks for costs that "reflect reality" (Chapter 6); this makes them the
world's own loss rates, in nats.

The model of one sensor is additive in log rates::

    -ln p(d, a, pan, colour) = c_d[row of d] + c_f[row of a] + c_p[row of pan] + c_m[colour]

fitted by weighted least squares over the measured cells. A cell with ``k``
detections in ``n`` frames is read as ``p = (k + 0.5) / (n + 1)`` (a
continuity correction, so that 0 and ``n`` detections give finite logs). Its
log rate has the binomial variance ``v = (1 - p) / ((n + 1) p)``, and it
weighs ``1 / (v + tau^2)``. ``tau^2`` is the variance between cells that the
additive model does not explain (Paule and Mandel 1982): 0 when the cells
scatter no more than their binomial variances allow (chi-square at most its
degrees of freedom), else the value that brings it there. Without it, a
wide row whose detection varies inside it (a distance row over which
detection fades) would be fitted to its cells that never miss, whose
binomial variance is nearly 0, and priced as if it never missed anywhere;
with it, such cells weigh alike and the cost is the row's mean log rate.
Frames in sequence with miss bursts also scatter more than binomially,
which ``tau^2`` absorbs as well.

Only sums are determined: adding ``s`` to every distance row and subtracting
it from every pan row changes no prediction. The convention fixes that: the
cheapest fitted field-of-view row, pan row and colour cost 0, and the
distance rows carry the level. A fitted distance cost below 0 (a sampling
wobble of a sensor that never misses) is raised to 0, since the format's
costs are non-negative.

Example:
    >>> import numpy as np
    >>> cells = np.array([[0, 0, 0, 0], [0, 0, 1, 0], [1, 0, 0, 0], [1, 0, 1, 0]])
    >>> p = np.exp(-np.array([0.1, 0.4, 0.6, 0.9]))  # c_d = (0.1, 0.6), c_p = (0, 0.3)
    >>> fit = fit_sensor(cells, np.round(p * 10**6), np.full(4, 10**6), (2, 1, 2, 1))
    >>> np.round(fit.distance, 2).tolist(), np.round(fit.pan, 2).tolist()
    ([0.1, 0.6], [0.0, 0.3])
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from formation_env.errors import ScenarioError

__all__ = ["FACTORS", "SensorFit", "corrected_rate", "fit_sensor", "log_rate_weight"]

FloatArray = NDArray[np.float64]

FACTORS = ("distance", "field_of_view", "pan", "marker")
"""The four factors of the additive model, in the column order of a cell's index."""


def corrected_rate(detected: ArrayLike, frames: ArrayLike) -> FloatArray:
    """The continuity-corrected detection rate ``(k + 0.5) / (n + 1)``, strictly in (0, 1)."""
    k = np.asarray(detected, dtype=np.float64)
    n = np.asarray(frames, dtype=np.float64)
    rate: FloatArray = (k + 0.5) / (n + 1.0)
    return rate


def log_rate_weight(detected: ArrayLike, frames: ArrayLike) -> FloatArray:
    """Weight of a cell's log rate: ``(n + 1) p / (1 - p)`` with the corrected ``p``.

    The inverse of the delta-method variance ``(1 - p) / (n p)`` of ``ln p``.
    """
    p = corrected_rate(detected, frames)
    n = np.asarray(frames, dtype=np.float64)
    weight: FloatArray = (n + 1.0) * p / (1.0 - p)
    return weight


@dataclass(frozen=True, eq=False)
class SensorFit:
    """Fitted costs of one sensor, in nats, under the convention of the module docstring.

    Attributes:
        distance: Cost per distance row; NaN for a row no cell measured.
        field_of_view: Cost per field-of-view row (cheapest fitted row 0); NaN likewise.
        pan: Cost per pan row (cheapest fitted row 0); NaN likewise.
        marker: Cost per colour (cheapest fitted colour 0); NaN likewise.
        residual: Weighted root-mean-square residual of the cells' ``-ln p``, nats.
        max_residual: Largest absolute residual of a cell's ``-ln p``, nats.
        model_error: ``tau``, the standard deviation between cells that the
            additive model does not explain, nats (0: none beyond sampling).
    """

    distance: FloatArray
    field_of_view: FloatArray
    pan: FloatArray
    marker: FloatArray
    residual: float
    max_residual: float
    model_error: float
    cells: int
    never_detected: dict[str, tuple[int, ...]]
    clipped: bool

    def factor(self, name: str) -> FloatArray:
        """The costs of factor ``name`` (one of :data:`FACTORS`)."""
        costs: FloatArray = getattr(self, name)
        return costs

    def predict(self, cells: ArrayLike) -> FloatArray:
        """``c_d + c_f + c_p + c_m`` of each cell of a ``(C, 4)`` row-index array, nats."""
        index = np.asarray(cells, dtype=np.intp)
        total: FloatArray = sum(  # type: ignore[assignment]
            self.factor(name)[index[:, k]] for k, name in enumerate(FACTORS)
        )
        return total


def _check(
    cells: NDArray[np.intp], detected: FloatArray, frames: FloatArray, sizes: tuple[int, ...]
) -> None:
    if cells.ndim != 2 or cells.shape[1] != len(FACTORS):
        raise ScenarioError("cells", f"expected shape (C, 4), got {cells.shape}")
    if detected.shape != (cells.shape[0],) or frames.shape != detected.shape:
        raise ScenarioError("detected", "needs one count per cell, as frames does")
    if len(sizes) != len(FACTORS) or any(s < 1 for s in sizes):
        raise ScenarioError("sizes", f"expected four row counts >= 1, got {sizes!r}")
    if cells.size and ((cells < 0).any() or (cells >= np.array(sizes)).any()):
        raise ScenarioError("cells", "a row index is out of range of its table")
    if (frames < 1).any() or (detected < 0).any() or (detected > frames).any():
        raise ScenarioError("detected", "counts must lie in 0..frames, with frames >= 1")


def _solve(
    design: FloatArray, target: FloatArray, variance: FloatArray, extra: float
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Least squares weighted ``1 / (variance + extra)``: solution, residuals, weights."""
    weight = 1.0 / (variance + extra)
    root = np.sqrt(weight)
    fitted = np.linalg.lstsq(design * root[:, None], target * root, rcond=None)[0]
    solution = np.asarray(fitted, dtype=np.float64)
    residuals: FloatArray = target - design @ solution
    return solution, residuals, weight


def _extra_variance(design: FloatArray, target: FloatArray, variance: FloatArray) -> float:
    """Paule-Mandel ``tau^2``: where ``sum(r^2 / (v + tau^2))`` equals the degrees of freedom.

    0 when the chi-square at ``tau^2 = 0`` is already at most the degrees of
    freedom (cells minus the rank of the design); found by bisection, as the
    chi-square falls as ``tau^2`` grows.
    """
    freedom = target.size - (np.linalg.matrix_rank(design) if target.size else 0)

    def excess(extra: float) -> float:
        _, residuals, weight = _solve(design, target, variance, extra)
        return float((weight * residuals**2).sum()) - freedom

    if freedom <= 0 or excess(0.0) <= 0.0:
        return 0.0
    low, high = 0.0, max(float(np.var(target)), 1e-6)
    while excess(high) > 0.0:
        low, high = high, high * 4.0
    for _ in range(50):
        middle = (low + high) / 2.0
        low, high = (middle, high) if excess(middle) > 0.0 else (low, middle)
    return high


def fit_sensor(
    cells: ArrayLike,
    detected: ArrayLike,
    frames: ArrayLike,
    sizes: Sequence[int],
) -> SensorFit:
    """Fit the additive cost model of one sensor to counts of detections.

    Args:
        cells: ``(C, 4)`` indices of each cell's distance row, field-of-view
            row, pan row and colour.
        detected: ``(C,)`` frames in which the target was detected.
        frames: ``(C,)`` frames measured per cell (>= 1).
        sizes: Number of distance rows, field-of-view rows, pan rows and colours.

    Returns:
        The fitted costs (see :class:`SensorFit`).

    Raises:
        ScenarioError: Shapes, indices or counts that do not fit together.
    """
    index = np.asarray(cells, dtype=np.intp)
    if index.size == 0:
        index = index.reshape(0, len(FACTORS))
    k = np.asarray(detected, dtype=np.float64).reshape(-1)
    n = np.asarray(frames, dtype=np.float64).reshape(-1)
    _check(index, k, n, tuple(sizes))
    offsets = np.concatenate([[0], np.cumsum(sizes)])
    design = np.zeros((index.shape[0], int(offsets[-1])))
    for column, offset in enumerate(offsets[:-1]):
        design[np.arange(index.shape[0]), offset + index[:, column]] = 1.0
    target = -np.log(corrected_rate(k, n))
    variance = 1.0 / log_rate_weight(k, n)
    extra = _extra_variance(design, target, variance)
    solution, residuals, weight = _solve(design, target, variance, extra)
    seen = np.asarray(design.any(axis=0), dtype=np.bool_)
    factors = [solution[a:b].copy() for a, b in itertools.pairwise(offsets)]
    masks = [seen[a:b] for a, b in itertools.pairwise(offsets)]
    for costs, mask in zip(factors, masks, strict=True):
        costs[~mask] = np.nan
    for costs, mask in zip(factors[1:], masks[1:], strict=True):
        if mask.any():
            shift = float(np.nanmin(costs))
            costs -= shift
            factors[0] += shift
    clipped = bool((factors[0][masks[0]] < 0).any())
    factors[0][masks[0]] = np.maximum(factors[0][masks[0]], 0.0)
    total = float(weight.sum())
    never = {
        name: tuple(int(r) for r in range(size) if masks[f][r] and not k[index[:, f] == r].any())
        for f, (name, size) in enumerate(zip(FACTORS, sizes, strict=True))
    }
    return SensorFit(
        distance=factors[0],
        field_of_view=factors[1],
        pan=factors[2],
        marker=factors[3],
        residual=float(np.sqrt((weight * residuals**2).sum() / total)) if total else 0.0,
        max_residual=float(np.abs(residuals).max()) if residuals.size else 0.0,
        model_error=float(np.sqrt(extra)),
        cells=int(index.shape[0]),
        never_detected=never,
        clipped=clipped,
    )
