"""Every team's leader on its course: path followers as ``(B, ...)`` arrays.

A :class:`~formation_env.world.courses.PathFollower` per team describes its
path (a new leader gets one that starts from where it is); the steering of
all of them runs in one compiled loop (:func:`formation_env.kernels.pursuit.pursue`),
which reads and writes the progress kept here.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from formation_env.kernels.pursuit import pursue
from formation_env.world.config import Course
from formation_env.world.courses import PathFollower

__all__ = ["LeaderPaths"]

FloatArray = npt.NDArray[np.float64]


class LeaderPaths:
    """The path followers of ``num_teams`` teams on ``course``."""

    def __init__(self, course: Course, num_teams: int) -> None:
        self.course = course
        template = PathFollower(course, np.zeros(2), 0.0)
        self._lookahead = template.lookahead
        self._max_turn = template.max_turn_rate
        self._slow = template.slow_distance
        m = len(template.points)
        self.followers: list[PathFollower] = [template] * num_teams
        self._points = np.zeros((num_teams, m, 2))
        self._cum = np.zeros((num_teams, m))
        self._length = np.zeros(num_teams)
        self._s = np.zeros(num_teams)
        self._segment = np.zeros(num_teams, dtype=np.int64)
        self._done = np.zeros(num_teams, dtype=np.bool_)
        for t in range(num_teams):
            self.set(t, PathFollower(course, np.zeros(2), 0.0))

    def set(self, team: int, follower: PathFollower) -> None:
        """Make ``follower`` (its path and progress) team ``team``'s."""
        self.followers[team] = follower
        self._points[team] = follower.points
        self._cum[team] = follower._cum
        self._length[team] = follower.length
        self._s[team] = follower._s
        self._segment[team] = follower._segment
        self._done[team] = follower._done

    def command(
        self,
        drive: npt.NDArray[np.bool_],
        positions: FloatArray,
        headings: FloatArray,
        leader: npt.NDArray[np.int64],
        forward: FloatArray,
        turn: FloatArray,
    ) -> None:
        """Write the leaders' commands into ``forward``, ``turn`` (``(B, N)``, m/s, rad/s).

        The leader of team ``b`` is robot ``leader[b]``, at ``positions[b]``
        (``(B, N, 2)``) facing ``headings[b]`` (``(B, N)``); teams without
        ``drive`` (paused) get zeros and keep their progress.
        """
        c = self.course
        pursue(
            self._points,
            self._cum,
            self._length,
            self._s,
            self._segment,
            self._done,
            drive,
            positions,
            headings,
            leader,
            self._lookahead,
            self._max_turn,
            self._slow,
            float(c.speed),
            float(c.tolerance),
            forward,
            turn,
        )

    @property
    def done(self) -> npt.NDArray[np.bool_]:
        """``(B,)`` whether each leader has come within the tolerance of its path's end."""
        return self._done

    @property
    def progress(self) -> FloatArray:
        """``(B,)`` fraction of each path covered, in [0, 1]."""
        covered = np.minimum(1.0, self._s / np.where(self._length > 0, self._length, 1.0))
        result: FloatArray = np.where(self._done | (self._length == 0.0), 1.0, covered)
        return result

    def progress_of(self, team: int) -> float:
        """Team ``team``'s :attr:`progress` (computed for that team alone)."""
        length = float(self._length[team])
        if self._done[team] or length == 0.0:
            return 1.0
        return min(1.0, float(self._s[team]) / length)

    def path(self, team: int) -> FloatArray:
        """``(M, 2)`` team ``team``'s polyline in world coordinates, m."""
        return self.followers[team].path
