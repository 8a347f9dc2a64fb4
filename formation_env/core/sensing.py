"""Every team's sensing step and loss bookkeeping, on ``(B, N)`` arrays.

:class:`BatchSensing` is the part of :class:`~formation_env.core.teams.TeamBatch`
that turns where the robots are and look into what they saw: each step it
draws every sensed team's detection uniforms and noise from the team's own
generator, asks the sensing kernel
(:func:`formation_env.kernels.sensing.sense_all`) for every robot's reading of
its target (with the target's colour factor, and for a world built from the
cost tables their factor), and counts losses: consecutive frames lost, little
and big losses, and the last reading held while lost. It keeps the detectors'
miss-burst state between steps. It knows nothing of physics, leaders or the
channel: it reads poses and pans, and the graph's arrays.

No Gymnasium or PettingZoo here. Units are SI (metres, radians).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.core.graphs import TeamGraphs
from formation_env.envs.options import EnvOptions
from formation_env.kernels.sensing import sense_all
from formation_env.kernels.steps import count_losses, draw_noise
from formation_env.world.detection import CostTables, cost_factors
from formation_env.world.faults import FaultState
from formation_env.world.sensing import Readings, detection_parameters, readings_of

__all__ = ["BatchSensing"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


class BatchSensing:
    """What ``B`` teams' robots sense of their targets each step, and their loss counts.

    Args:
        options: The validated options (detection model, loss thresholds).
        graphs: The teams' control graphs (targets, active sensors, limits,
            colour factors), read at every step.
        radii: ``(N,)`` body radii for occlusion, m.
        segments: ``(S, 2, 2)`` obstacle segments, m.

    Attributes:
        flags: ``(B, N, 6)`` the last readings' flags (in range, in view,
            line of sight, visible, detected, detector), as sensed.
        values: ``(B, N, 5)`` the last readings' probability, measured
            distance and bearing, true distance and bearing.
        frames_lost: ``(B, N)`` consecutive frames each follower has not
            detected its target.
        little: ``(B, N)`` losses that reached ``little_loss + 1`` frames.
        big: ``(B, N)`` losses that reached ``big_loss + 1`` frames.
        last: ``(B, N, 2)`` last measured separation (m) and bearing (rad).
        detector: ``(B, N, N)`` whether observer ``i``'s detector fired at
            the last frame for target ``j`` (the miss-burst chain's state).
        working: ``(B, N)`` whether each active sensor works (faults).
    """

    def __init__(
        self, options: EnvOptions, graphs: TeamGraphs, radii: FloatArray, segments: FloatArray
    ) -> None:
        self.options = options
        self.graphs = graphs
        self.radii = radii
        self.segments = segments
        model = options.detection
        self._model = detection_parameters(model, bursts=model.miss_correlation > 0.0)
        # A world built from the tables: their factor, each step (None: not so built).
        self._cost_tables = CostTables.of(options.scenario) if model.from_costs else None
        b, n = graphs.num_teams, len(graphs.names)
        self.frames_lost = np.zeros((b, n), dtype=np.int64)
        self.little = np.zeros((b, n), dtype=np.int64)
        self.big = np.zeros((b, n), dtype=np.int64)
        self.last = np.zeros((b, n, 2))
        self.detector = np.ones((b, n, n), dtype=np.bool_)
        self.working = np.ones((b, n), dtype=np.bool_)
        self.flags = np.zeros((b, n, 6), dtype=np.bool_)
        self.values = np.full((b, n, 5), np.nan)
        self._every_team = np.ones(b, dtype=np.bool_)
        self._draws = np.empty((b, n))  # this step's detection draws and noise (scratch)
        self._noise = np.empty((b, 2 * n))
        self._readings: Readings | None = None

    def restart(self, rows: npt.NDArray[np.intp]) -> None:
        """Teams ``rows`` start an episode: no losses, every detector just fired."""
        self.frames_lost[rows] = 0
        self.little[rows] = 0
        self.big[rows] = 0
        self.last[rows] = 0.0
        self.detector[rows] = True

    def forget(self, team: int, robot: int) -> None:
        """``robot`` of ``team`` has a new target: a fresh loss count, no last reading."""
        self.frames_lost[team, robot] = 0
        self.last[team, robot] = 0.0

    def sense(
        self,
        rngs: Any,
        positions: FloatArray,
        headings: FloatArray,
        pans: FloatArray,
        faults: Sequence[FaultState] | None,
        rows: npt.NDArray[np.intp] | None = None,
    ) -> None:
        """Sense every team, or only the teams ``rows`` (the others keep their readings).

        Only the sensed teams draw from their generators, and their readings
        count towards their losses.

        Args:
            rngs: The teams' sensing generators as a numba typed list.
            positions: ``(B, N, 2)`` robot centres, m.
            headings: ``(B, N)`` headings, rad.
            pans: ``(B, N)`` pans of the active sensors, rad.
            faults: Each team's fault state (``None``: no faults at all).
            rows: The teams to sense (default: all).
        """
        g = self.graphs
        b, n = self.frames_lost.shape
        sensed = self._every_team
        if rows is not None and len(rows) < b:
            sensed = np.zeros(b, dtype=np.bool_)
            sensed[rows] = True
        draws, noise = self._draws, self._noise
        draw_noise(rngs, sensed, draws, noise)
        if faults is not None:
            self.working = np.stack(
                [f.working(g.sensors[t], g.targets[t]) for t, f in enumerate(faults)]
            )
        flags = np.empty((b, n, 6), dtype=np.bool_)
        values = np.empty((b, n, 5))
        if not sensed.all():  # the others keep this step's readings
            flags[:] = self.flags
            values[:] = self.values
        limits = g.limits
        visibility = g.visibility
        if self._cost_tables is not None:
            visibility = visibility * cost_factors(
                self._cost_tables, positions, headings, pans, g.targets, g.sensors
            )
        sense_all(
            positions,
            headings,
            pans,
            g.targets,
            self.working,
            limits.fov_min,
            limits.fov_max,
            limits.range_min,
            limits.range_max,
            self.radii,
            visibility,
            self.segments,
            self._model,
            self.detector,
            sensed,
            draws,
            noise,
            flags,
            values,
        )
        opts = self.options
        count_losses(
            flags,
            values,
            g.targets,
            sensed,
            self.frames_lost,
            self.little,
            self.big,
            self.last,
            opts.little_loss,
            opts.big_loss,
        )
        self.flags, self.values = flags, values
        self._readings = None

    @property
    def readings(self) -> Readings:
        """This step's readings of every team: ``(B, N)`` views (built when first asked)."""
        if self._readings is None:
            self._readings = readings_of(self.flags, self.values)
        return self._readings
