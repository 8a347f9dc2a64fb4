"""The per-agent ``infos`` of a step, built from one team's formation metrics.

The metrics themselves are computed for whole batches by
:func:`formation_env.core.measures.team_metrics`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.core.measures import StepMetrics

__all__ = ["StepMetrics", "step_infos"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


def step_infos(
    agents: Sequence[str],
    edges: Sequence[tuple[str | None, str | None]],
    detected: BoolArray,
    frames_lost: npt.NDArray[np.int64],
    little: npt.NDArray[np.int64],
    big: npt.NDArray[np.int64],
    hidden: npt.NDArray[np.int64],
    faults: Mapping[str, list[tuple[str, str | None]]],
    metrics: StepMetrics,
    team: dict[str, Any],
) -> dict[str, dict[str, Any]]:
    """The ``infos`` dict of a step: per agent its edge, loss counters, faults and errors.

    ``hidden`` holds each robot's ``hidden_target_steps`` so far (steps whose
    target was in range and in view but hidden); ``team`` is the one dict
    every agent shares (``connected``, ``leader``, ``collisions`` so far, ...).
    """
    columns = zip(
        agents,
        edges,
        detected.tolist(),
        frames_lost.tolist(),
        little.tolist(),
        big.tolist(),
        hidden.tolist(),
        metrics.position_error_m.tolist(),
        metrics.distance_error_m.tolist(),
        np.degrees(metrics.angle_error_rad).tolist(),
        metrics.in_distance.tolist(),
        metrics.in_angle.tolist(),
        metrics.leader_offset_m.tolist(),
        strict=True,
    )
    return {
        agent: {
            "target": edge[0],
            "sensor": edge[1],
            "detected": seen,
            "frames_lost": lost,
            "little_losses": n_little,
            "big_losses": n_big,
            "hidden_target_steps": n_hidden,
            "faults": faults.get(agent, []),
            "position_error_m": position,
            "distance_error_m": distance,
            "angle_error_deg": angle,
            "in_distance": in_distance,
            "in_angle": in_angle,
            "leader_offset_m": offset,
            "team": team,
        }
        for (
            agent,
            edge,
            seen,
            lost,
            n_little,
            n_big,
            n_hidden,
            position,
            distance,
            angle,
            in_distance,
            in_angle,
            offset,
        ) in columns
    }
