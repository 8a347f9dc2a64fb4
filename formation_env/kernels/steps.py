"""Loss counting and observations of every team, in compiled loops.

:func:`count_losses` and :func:`fill_observations` do, robot by robot, what
:class:`formation_env.core.TeamBatch` documents for a step after sensing: a
follower's run of lost frames, the little and big losses it completes, the
last reading held while lost, and the 22 observation values (float32).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt
from numba import njit
from numba.typed import List

__all__ = [
    "count_losses",
    "draw_noise",
    "fill_observations",
    "generator_list",
    "observe_team",
    "set_generator",
]

F = npt.NDArray[np.float64]
I = npt.NDArray[np.int64]  # noqa: E741
B = npt.NDArray[np.bool_]


@njit(cache=True)
def count_losses(
    flags: B,
    values: F,
    targets: I,
    rows: B,
    frames_lost: I,
    little: I,
    big: I,
    last: F,
    little_loss: int,
    big_loss: int,
) -> None:
    """Count this step's lost frames of the teams in ``rows`` (arrays updated in place).

    Args:
        flags: ``(B, N, 6)`` the readings' flags (column 4: detected).
        values: ``(B, N, 5)`` the readings' values (columns 1, 2: measured
            distance in m and bearing in rad).
        targets: ``(B, N)`` target per robot, -1 for none.
        rows: ``(B,)`` the teams whose step this is.
        frames_lost: ``(B, N)`` consecutive frames without a detection.
        little: ``(B, N)`` runs that reached ``little_loss + 1`` frames.
        big: ``(B, N)`` runs that reached ``big_loss + 1`` frames.
        last: ``(B, N, 2)`` the last measured distance and bearing.
        little_loss: Frames of a normal loss.
        big_loss: Frames that declare the target lost.
    """
    teams, n = targets.shape
    for b in range(teams):
        if not rows[b]:
            continue
        for i in range(n):
            seen = flags[b, i, 4]
            following = targets[b, i] >= 0
            lost = 0 if seen or not following else frames_lost[b, i] + 1
            frames_lost[b, i] = lost
            if following and lost == little_loss + 1:
                little[b, i] += 1
            if following and lost == big_loss + 1:
                big[b, i] += 1
            if seen:
                last[b, i, 0] = values[b, i, 1]
                last[b, i, 1] = values[b, i, 2]


@njit(cache=True)
def fill_observations(
    static: F,
    flags: B,
    values: F,
    pans: F,
    frames_lost: I,
    speeds: F,
    turns: F,
    inbox: I,
    last: F,
    columns: I,
    out: npt.NDArray[np.float32],
) -> None:
    """Every robot's observation vector into ``out`` (``(B, N, 22)`` float32).

    ``static`` holds the columns fixed by the control graph; ``columns`` gives
    the indices of detected, separation, bearing, pan, frames_lost, speed,
    turn_rate, inbox, last_separation and last_bearing, in that order. A
    reading not detected shows 0 separation and bearing.
    """
    for b in range(static.shape[0]):
        observe_team(b, static, flags, values, pans, frames_lost, speeds, turns, inbox, last,
                     columns, out)  # fmt: skip


@njit(cache=True)
def observe_team(
    b: int,
    static: F,
    flags: B,
    values: F,
    pans: F,
    frames_lost: I,
    speeds: F,
    turns: F,
    inbox: I,
    last: F,
    columns: I,
    out: npt.NDArray[np.float32],
) -> None:
    """:func:`fill_observations` of team ``b`` alone (its rows of ``out``)."""
    n, width = static.shape[1], static.shape[2]
    for i in range(n):
        for k in range(width):
            out[b, i, k] = np.float32(static[b, i, k])
        seen = flags[b, i, 4]
        out[b, i, columns[0]] = 1.0 if seen else 0.0
        out[b, i, columns[1]] = np.float32(values[b, i, 1]) if seen else 0.0
        out[b, i, columns[2]] = np.float32(values[b, i, 2]) if seen else 0.0
        out[b, i, columns[3]] = np.float32(pans[b, i])
        out[b, i, columns[4]] = np.float32(frames_lost[b, i])
        out[b, i, columns[5]] = np.float32(speeds[b, i])
        out[b, i, columns[6]] = np.float32(turns[b, i])
        out[b, i, columns[7]] = np.float32(inbox[b, i])
        out[b, i, columns[8]] = np.float32(last[b, i, 0])
        out[b, i, columns[9]] = np.float32(last[b, i, 1])


@njit(cache=True)
def draw_noise(rngs: Any, rows: B, draws: F, noise: F) -> None:
    """Each sensed team's draws for this step, from its own generator.

    ``rngs[b]`` (a ``numpy.random.Generator``; numba draws the same stream as
    NumPy) gives team ``b``'s ``N`` uniforms into ``draws[b]``, then its
    ``2 N`` standard normals into ``noise[b]``, for the teams in ``rows``.
    """
    for b in range(draws.shape[0]):
        if not rows[b]:
            continue
        rng = rngs[b]
        for i in range(draws.shape[1]):
            draws[b, i] = rng.random()
        for i in range(noise.shape[1]):
            noise[b, i] = rng.standard_normal()


# numba compiles a typed list's methods for each item type on first use, and
# does not cache them: about 1.5 s per process for a list of Generators. Made
# inside these cached kernels, the list's code is compiled once, on disk.
@njit(cache=True)
def _start_list(first: Any) -> Any:
    out = List()
    out.append(first)
    return out


@njit(cache=True)
def _append(items: Any, item: Any) -> None:
    items.append(item)


@njit(cache=True)
def set_generator(items: Any, index: int, generator: Any) -> None:
    """``items[index] = generator`` in a list made by :func:`generator_list`."""
    items[index] = generator


def generator_list(generators: list[np.random.Generator]) -> Any:
    """``generators`` (at least one) as the numba typed list :func:`draw_noise` reads."""
    items = _start_list(generators[0])
    for generator in generators[1:]:
        _append(items, generator)
    return items
