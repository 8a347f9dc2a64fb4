"""Formation metrics of one step, and the per-agent ``infos`` built from them.

Errors are measured as the thesis measured them (Section 5.1): against the
ideal place of each follower relative to its target, in the frame of the
direction of movement (the leader's heading). The evaluation uses the same
functions, so the env's rewards and the evaluation's numbers agree.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.world.angles import wrap_angle

__all__ = ["StepMetrics", "formation_metrics", "step_infos"]

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class StepMetrics:
    """Formation metrics of one step; per robot arrays are 0 for the leader.

    Attributes:
        position_error_m: Distance from the follower's ideal place, m.
        distance_error_m: ``|separation - desired separation|``, m.
        angle_error_rad: ``|bearing - desired bearing|`` in the leader's frame, rad.
        in_distance: Distance error within the tolerance.
        in_angle: Angle error within the tolerance.
        leader_offset_m: ``(N, 2)`` each robot's place relative to the leader
            in the leader's frame (x ahead, y to the left), m: what the
            thesis's average-formation figures plot (Figures 5.6, 5.10).
        connected: The graph is legal and no follower is in a big loss.
        legal: Every follower has a path to the leader.
    """

    position_error_m: FloatArray
    distance_error_m: FloatArray
    angle_error_rad: FloatArray
    in_distance: BoolArray
    in_angle: BoolArray
    leader_offset_m: FloatArray
    connected: bool
    legal: bool


def formation_metrics(
    positions: FloatArray,
    lead_heading: float,
    target_or_self: npt.NDArray[np.int64],
    follows: BoolArray,
    offsets: FloatArray,
    desired: FloatArray,
    *,
    leader: int,
    connected: bool,
    legal: bool,
    distance_tolerance: float,
    angle_tolerance: float,
) -> StepMetrics:
    """Errors of every follower against its current edge.

    Args:
        positions: ``(N, 2)`` robot positions, m.
        lead_heading: Heading of the leader (the direction of movement), rad.
        target_or_self: Each robot's target id, its own id for the leader.
        follows: Whether each robot has a target.
        offsets: ``(N, 2)`` formation offset of each target from its follower, m.
        desired: ``(N, 2)`` desired separation (m) and bearing (rad) of each edge.
        leader: Index of the leader.
        connected: Team connectivity of this step.
        legal: Whether the control graph is legal.
        distance_tolerance: m.
        angle_tolerance: rad.
    """
    target = positions[target_or_self]
    rel = target - positions
    distance = np.hypot(rel[:, 0], rel[:, 1])
    bearing = np.arctan2(rel[:, 1], rel[:, 0]) - lead_heading
    c, s = math.cos(lead_heading), math.sin(lead_heading)
    rotation = np.array([[c, s], [-s, c]])
    miss = positions - (target - offsets @ rotation)
    position_error = np.hypot(miss[:, 0], miss[:, 1])
    distance_error = np.abs(distance - desired[:, 0])
    angle_error = np.abs(wrap_angle(bearing - desired[:, 1]))
    position_error[~follows] = distance_error[~follows] = angle_error[~follows] = 0.0
    return StepMetrics(
        position_error_m=position_error,
        distance_error_m=distance_error,
        angle_error_rad=angle_error,
        in_distance=distance_error <= distance_tolerance,
        in_angle=angle_error <= angle_tolerance,
        leader_offset_m=(positions - positions[leader]) @ rotation.T,
        connected=connected,
        legal=legal,
    )


def step_infos(
    agents: Sequence[str],
    edges: Sequence[tuple[str | None, str | None]],
    detected: BoolArray,
    frames_lost: npt.NDArray[np.int64],
    little: npt.NDArray[np.int64],
    big: npt.NDArray[np.int64],
    faults: Mapping[str, list[tuple[str, str | None]]],
    metrics: StepMetrics,
    team: dict[str, Any],
) -> dict[str, dict[str, Any]]:
    """The ``infos`` dict of a step: per agent its edge, loss counters, faults and errors."""
    columns = zip(
        agents,
        edges,
        detected.tolist(),
        frames_lost.tolist(),
        little.tolist(),
        big.tolist(),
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
            position,
            distance,
            angle,
            in_distance,
            in_angle,
            offset,
        ) in columns
    }
