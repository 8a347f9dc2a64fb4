"""The motion of the sensor heads: each step's pan, within its rate and limits.

:func:`clip_pan` moves every robot's sensor head by its pan-rate command
(compiled: :func:`formation_env.kernels.drive.move_pans`), for one team or a
batch, and holds stuck heads where a fault left them. It is the one place
where pans move; what a sensor sees at its pan is sensing's
(:mod:`formation_env.world.sensing`, which re-exports :func:`clip_pan`), so
the head's motion is kept apart from it. SI units (rad, rad/s, s).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from formation_env.errors import ScenarioError
from formation_env.kernels.drive import move_pans
from formation_env.world.sensor_geometry import PanLimits
from formation_env.world.sight import _floats

__all__ = ["clip_pan"]

FloatArray = NDArray[np.float64]


def clip_pan(
    pans: FloatArray,
    rate_cmd: FloatArray,
    dt: float,
    geometry: PanLimits,
    max_rate: FloatArray,
    stuck: FloatArray | None = None,
) -> FloatArray:
    """Move each sensor head by a pan-rate command for one step, within its limits.

    The rate is clipped to ``[-max_rate, max_rate]``, integrated over ``dt``,
    and the new pan clipped to ``[pan_min, pan_max]`` (a pan outside the
    limits, e.g. after switching sensors, snaps to the nearest limit).

    This is the one place where pans move: the env and the batched core both
    call it, with ``(N,)`` arrays for one team or ``(B, N)`` for a batch.

    Args:
        pans: Current pans from the heading, the shape of ``geometry.pan_min``, rad.
        rate_cmd: Commanded pan rates, the same shape, rad/s.
        dt: Step length, s.
        geometry: Limits of the active sensors
            (:class:`~formation_env.world.sensor_geometry.SensorGeometry`, or
            the batch's ``(B, N)`` limits).
        max_rate: Largest pan rate of each robot's head, shape (N,), rad/s.
        stuck: Optional pan each head is stuck at (NaN: free), the shape of
            ``pans``, rad, as :meth:`~formation_env.world.faults.FaultState.stuck_pan`
            gives; a stuck head stays there, within its limits (a fault's
            angle beyond them holds the head at the nearest limit).

    Raises:
        ScenarioError: ``dt`` is not a positive finite number, or an array
            has the wrong shape.

    Example:
        >>> from formation_env.world.sensor_geometry import SensorGeometry
        >>> g = SensorGeometry.uniform(2, pan=(-1.0, 1.0), fov=(-0.5, 0.5), range_=(0.0, 2.0))
        >>> clip_pan(np.array([0.0, 0.9]), np.array([5.0, 5.0]), 0.1, g, np.full(2, 2.0))
        array([0.2, 1. ])
    """
    if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
        raise ScenarioError("dt", f"expected a positive finite step in seconds, got {dt!r}")
    shape = np.shape(geometry.pan_min)
    pan = _shaped(pans, shape, "pans")
    limit = _shaped(max_rate, shape[-1:], "max_rate")
    rate = _shaped(rate_cmd, shape, "rate_cmd")
    held = np.zeros((0, 0)) if stuck is None else _shaped(stuck, shape, "stuck")
    rows = (1, shape[0]) if len(shape) == 1 else shape
    out = np.empty(rows)
    move_pans(
        _floats(pan.reshape(rows)),
        _floats(rate.reshape(rows)),
        _floats(limit),
        float(dt),
        _floats(np.reshape(geometry.pan_min, rows)),
        _floats(np.reshape(geometry.pan_max, rows)),
        _floats(held.reshape(rows) if held.size else held),
        out,
    )
    result: FloatArray = out.reshape(shape)
    return result


def _shaped(value: object, shape: tuple[int, ...], name: str) -> FloatArray:
    """Return ``value`` as a float array of ``shape``, or raise naming ``name``."""
    array: FloatArray = np.asarray(value, dtype=np.float64)
    if array.shape != shape:
        raise ScenarioError(name, f"expected an array of shape {shape}, got shape {array.shape}")
    return array
