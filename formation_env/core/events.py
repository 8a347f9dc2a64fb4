"""Episode counters of every team of a batch: hidden targets and collisions.

:class:`EpisodeEvents` keeps, per team of a :class:`~formation_env.core.TeamBatch`,

* ``hidden_target_steps``: per robot, the steps in which its target was
  within its sensor's distance range and field of view but hidden by a third
  robot's body or an obstacle (the readings' ``in_range & in_view &
  ~line_of_sight``; the leader and robots without a target never count);
* ``collisions``: the contacts *begun* between two robots or between a robot
  and an obstacle (or an arena wall). A pair that stays in contact counts
  once; it counts again when it separates and touches again. Contacts are
  decided after each step from the poses (:mod:`formation_env.world.contacts`),
  so a contact begun and ended within one step's substeps is not seen.

Both count steps only: a reset zeroes them, and the touching pairs of the
start poses began before the episode (they count nothing). Everything is
computed in one compiled loop for all teams
(:func:`formation_env.kernels.events.record_events`) and reads only the
state, so it changes no trajectory. Units: m.
"""

from __future__ import annotations

from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt

from formation_env.kernels.events import record_events
from formation_env.world.contacts import CONTACT_TOLERANCE, ObstacleShapes

__all__ = ["EpisodeEvents"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]
_Array = TypeVar("_Array", bound=npt.NDArray[Any])


class EpisodeEvents:
    """Hidden-target steps and collisions of ``num_teams`` teams (see the module docstring).

    Args:
        shapes: The obstacles (the arena's walls included).
        radii: ``(N,)`` body radii, m.
        num_teams: ``B``.
        tolerance: Gap in metres up to which shapes touch.
    """

    def __init__(
        self,
        shapes: ObstacleShapes,
        radii: FloatArray,
        num_teams: int,
        tolerance: float = CONTACT_TOLERANCE,
    ) -> None:
        n = radii.shape[0]
        self.shapes = shapes
        self.tolerance = float(tolerance)
        self._radii = np.ascontiguousarray(radii, dtype=np.float64)
        # Per team the hidden-target steps of each robot, then the contacts begun.
        self._counts = np.zeros((num_teams, n + 1), dtype=np.int64)
        self._touching = np.zeros((num_teams, n, n + shapes.count), dtype=np.bool_)
        self._every_team = np.ones(num_teams, dtype=np.bool_)

    def restart(self, teams: npt.NDArray[np.intp], positions: FloatArray, flags: BoolArray) -> None:
        """Zero the counters of ``teams`` and note which pairs touch at their start poses.

        Args:
            teams: Indices of the teams just reset.
            positions: ``(B, N, 2)`` robot centres, m.
            flags: ``(B, N, 6)`` the sensing flags (not counted).
        """
        rows = np.zeros(self._every_team.shape, dtype=np.bool_)
        rows[teams] = True
        self._counts[rows] = 0
        self._record(positions, flags, rows, False)

    def step(self, positions: FloatArray, flags: BoolArray, rows: BoolArray | None = None) -> None:
        """Count one step of every team (or of the teams ``rows``) from its poses and flags.

        Args:
            positions: ``(B, N, 2)`` robot centres, m, after the step.
            flags: ``(B, N, 6)`` this step's sensing flags
                (:func:`formation_env.world.sensing.readings_of`'s layout).
            rows: ``(B,)`` bool, the teams that stepped (default: all); the
                others' counters and touching pairs are untouched.
        """
        self._record(positions, flags, self._every_team if rows is None else rows, True)

    def _record(
        self, positions: FloatArray, flags: BoolArray, rows: BoolArray, count: bool
    ) -> None:
        """Run the kernel on the teams ``rows`` (``count``: the step counts)."""
        s = self.shapes
        record_events(
            positions, self._radii, flags, s.edges, s.parts, s.boxes, self.tolerance, rows,
            count, self._touching, self._counts,
        )  # fmt: skip

    @property
    def hidden_target_steps(self) -> IntArray:
        """``(B, N)`` steps of the episode in which each robot's target was hidden."""
        return _frozen(self._counts[:, :-1])

    @property
    def collisions(self) -> IntArray:
        """``(B,)`` contacts begun in the episode (robot-robot and robot-obstacle)."""
        return _frozen(self._counts[:, -1])

    @property
    def touching(self) -> BoolArray:
        """``(B, N, N + K)`` the pairs touching after the last step.

        Laid out as :func:`formation_env.world.contacts.touching` lays out one team's.
        """
        return _frozen(self._touching)


def _frozen(array: _Array) -> _Array:
    view = array.view()
    view.flags.writeable = False
    return view
