"""Target-motion estimation from a follower's own sensor: odometry plus an alpha-beta filter.

The separation-bearing laws need the target's position, heading, speed and
turn rate, none of which a follower observes. :class:`TargetTracker` estimates
them from what the follower itself measures (SI units: m, rad, s):

* **Own odometry.** The follower dead-reckons its pose ``(x, y, theta)`` in a
  private frame (its start pose is the origin, facing +x) from its observed
  forward speed ``v`` and turn rate ``w``, one step of ``dt`` seconds at a time:
  ``x += v dt cos(theta + w dt / 2)``, ``y += v dt sin(theta + w dt / 2)``,
  ``theta += w dt``.
* **Target position.** A detection at separation ``s`` and bearing ``b`` (from
  the heading) puts the target at ``z = (x, y) + s (cos(theta + b), sin(theta + b))``.
* **Alpha-beta filter.** Prediction ``p <- p + u dt``; with a detection, residual
  ``r = z - p``, ``p <- p + alpha r``, ``u <- u + (beta / dt) r``. A residual
  longer than ``reset_distance`` restarts the position at ``z`` (the track was
  wrong, e.g. after a long loss). The first corrections of a track use the
  larger gains of a growing-memory least-squares fit, ``alpha_n = 2 (2n - 1) /
  (n (n + 1))`` and ``beta_n = 6 / (n (n + 1))`` (``n`` counted from 3), until they
  fall to ``alpha`` and ``beta``: the velocity is learnt in a few steps.
* **Heading and turn rate.** ``theta_i = atan2(u)`` while ``|u|`` exceeds
  ``heading_speed`` and the filter has settled (``beta_n <= 3 beta``), else the
  previous value (initially the follower's own heading, which at the start of
  an episode is the formation's heading);
  ``omega_i`` is the exponentially smoothed (constant ``turn_smoothing``)
  change of ``theta_i`` per second.
* **Losses.** Between detections the track is predicted with its velocity
  (dead reckoning). After ``coast_time`` seconds without a detection it is
  *stale*: its velocity decays with time constant ``stale_decay`` seconds, so
  the follower slows down and stops where it last expected the target.

* **Course (smoothed heading, turn rate and speed).** The heading ``theta_i``
  above is noisy (a few cm of sensor noise per step against 1.2 cm of target
  motion) and lags in turns. A second, slower alpha-beta filter on the angle
  gives the course ``theta_c`` and its rate ``omega_c``: predicted
  ``theta_c += omega_c dt`` every step; with a settled heading sample,
  ``r = wrap(theta_i - theta_c)``, ``theta_c += course_alpha r``,
  ``omega_c += (course_beta / dt) r`` (a constant turn rate is tracked without
  lag). The course speed is low-passed: ``v_c += speed_smoothing (|u| - v_c)``.
  Initially ``theta_c`` is the follower's own heading (the formation's at the
  start), ``omega_c = 0`` and ``v_c`` the follower's own speed. While the
  estimate is stale, ``omega_c`` and ``v_c`` decay like the velocity.

A new track (a new edge, or the first detection) starts with the follower's
own velocity and heading: robots of a formation move alike.

**Layout.** The trackers of ``B`` teams of ``N`` robots live in one
:class:`TrackerBank`: a ``(B, N, 14)`` float64 state array, a ``(B, N)`` bool
array ``has_track`` and a ``(B, N)`` int64 array ``updates``. The numba kernels
of :mod:`~formation_env.baselines.tracker_kernels` (``track_step``, ``track_update``,
``track_restart``, ``view_heading``) advance one robot ``(b, n)`` of it; the
controller's kernel calls them in its loop over teams and robots.
:class:`TargetTracker` is one robot's view of a bank (or a bank of its own).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from formation_env.baselines import tracker_kernels as k
from formation_env.baselines.tracker_kernels import hypot_py
from formation_env.world import angles

__all__ = ["TargetTracker", "TrackerBank"]

Floats = npt.NDArray[np.float64]
Flags = npt.NDArray[np.bool_]
Counts = npt.NDArray[np.int64]


class TrackerBank:
    """The :class:`TargetTracker` state of ``B`` teams of ``N`` robots, as arrays.

    Args:
        shape: ``(B, N)``.
        params: The tracker's parameters, in :class:`TargetTracker`'s argument order.

    Attributes:
        params: ``(12,)`` float64 parameter vector.
        state: ``(B, N, 14)`` float64 state (columns ``X`` ... ``LOST_TIME``).
        has_track: ``(B, N)`` bool, whether there is a target estimate.
        updates: ``(B, N)`` int64, corrections of the current track.
    """

    def __init__(self, shape: tuple[int, int], params: Sequence[float]) -> None:
        if len(params) != k.NUM_PARAMS:
            raise ValueError(f"expected {k.NUM_PARAMS} tracker parameters, got {len(params)}")
        self.params: Floats = np.array([float(v) for v in params], dtype=np.float64)
        self.state: Floats = np.zeros((*shape, k.NUM_COLUMNS), dtype=np.float64)
        self.has_track: Flags = np.zeros(shape, dtype=np.bool_)
        self.updates: Counts = np.zeros(shape, dtype=np.int64)

    def reset(self, teams: Sequence[int] | None = None) -> None:
        """Forget odometry and estimates of all teams, or of the team indices ``teams``."""
        index = slice(None) if teams is None else np.asarray(teams, dtype=np.intp)
        self.state[index] = 0.0
        self.has_track[index] = False
        self.updates[index] = 0


class TargetTracker:
    """One follower's odometry and its estimate of its target's motion (see module docstring).

    Built from the parameters, it owns a one-robot :class:`TrackerBank`;
    :meth:`view` gives robot ``(b, n)`` of an existing bank instead (the
    controllers' ``trackers``). Either way it reads and advances the bank's arrays.

    Args:
        dt: Step, s. The others: as :class:`~formation_env.baselines.gains.ControllerGains`.

    Attributes:
        x: Own position in the odometry frame, m.
        y: Own position in the odometry frame, m.
        theta: Own heading in the odometry frame, rad.
        speed: Own last observed forward speed, m/s.
        has_track: Whether there is a target estimate (a detection since the last restart).
        px: Estimated target position, m.
        py: Estimated target position, m.
        ux: Estimated target velocity, m/s.
        uy: Estimated target velocity, m/s.
        heading: Estimated target heading in the odometry frame, rad.
        turn_rate: Estimated target turn rate, rad/s.
        course: Smoothed target heading ``theta_c`` in the odometry frame, rad.
        course_rate: Smoothed target turn rate ``omega_c``, rad/s.
        course_speed: Smoothed target speed ``v_c``, m/s.
        lost_time: Seconds since the last detection (0 while detected).
        updates: Corrections of the current track.
    """

    def __init__(
        self,
        dt: float,
        alpha: float,
        beta: float,
        heading_speed: float,
        turn_smoothing: float,
        coast_time: float,
        stale_decay: float,
        reset_distance: float,
        course_alpha: float = 1.0,
        course_beta: float = 0.0,
        speed_smoothing: float = 1.0,
        prior_speed: float = 0.0,
    ) -> None:
        params = [dt, alpha, beta, heading_speed, turn_smoothing, coast_time, stale_decay]
        params += [reset_distance, course_alpha, course_beta, speed_smoothing, prior_speed]
        self._bank, self._b, self._n = TrackerBank((1, 1), params), 0, 0

    @classmethod
    def view(cls, bank: TrackerBank, b: int, n: int) -> TargetTracker:
        """Robot ``n`` of team ``b`` of ``bank``."""
        tracker = cls.__new__(cls)
        tracker._bank, tracker._b, tracker._n = bank, b, n
        return tracker

    def _get(self, column: int) -> float:
        return float(self._bank.state[self._b, self._n, column])

    x = property(lambda self: self._get(k.X))
    y = property(lambda self: self._get(k.Y))
    theta = property(lambda self: self._get(k.THETA))
    speed = property(lambda self: self._get(k.SPEED))
    px = property(lambda self: self._get(k.PX))
    py = property(lambda self: self._get(k.PY))
    ux = property(lambda self: self._get(k.UX))
    uy = property(lambda self: self._get(k.UY))
    heading = property(lambda self: self._get(k.HEADING))
    turn_rate = property(lambda self: self._get(k.TURN_RATE))
    course = property(lambda self: self._get(k.COURSE))
    course_rate = property(lambda self: self._get(k.COURSE_RATE))
    course_speed = property(lambda self: self._get(k.COURSE_SPEED))
    lost_time = property(lambda self: self._get(k.LOST_TIME))

    @property
    def has_track(self) -> bool:
        """Whether there is a target estimate."""
        return bool(self._bank.has_track[self._b, self._n])

    @property
    def updates(self) -> int:
        """Corrections of the current track."""
        return int(self._bank.updates[self._b, self._n])

    @property
    def stale(self) -> bool:
        """Whether the estimate has gone without a detection for longer than ``coast_time``."""
        return bool(self.lost_time > self._bank.params[k.COAST_TIME])

    @property
    def target_speed(self) -> float:
        """Estimated forward speed of the target, m/s."""
        return hypot_py(self.ux, self.uy)

    def restart(self) -> None:
        """Forget the target estimate (keep the odometry): a new edge or episode."""
        bank = self._bank
        k.track_restart(bank.state, bank.has_track, bank.updates, self._b, self._n)

    def step(self, speed: float, turn_rate: float) -> None:
        """Advance the odometry by one step at the observed ``speed`` and ``turn_rate``."""
        bank = self._bank
        k.track_step(bank.params, bank.state, bank.has_track, self._b, self._n, speed, turn_rate)

    def update(self, separation: float, bearing: float) -> None:
        """Correct the estimate with a detection (separation m, bearing rad from the heading)."""
        bank = self._bank
        k.track_update(
            bank.params, bank.state, bank.has_track, bank.updates, self._b, self._n,
            float(separation), float(bearing),
        )  # fmt: skip

    def relative(self) -> tuple[float, float]:
        """Estimated separation (m) and bearing from the own heading (rad) of the target."""
        dx, dy = self.px - self.x, self.py - self.y
        return hypot_py(dx, dy), angles.wrap(math.atan2(dy, dx) - self.theta)

    def view_heading(self, heading: float, low: float, high: float) -> float | None:
        """``heading`` moved to keep the target's bearing within ``[low, high]``, or None.

        See :func:`~formation_env.baselines.tracker_kernels.view_heading`: None when
        ``heading`` already keeps the target in view, or the estimate is missing or stale.
        """
        bank = self._bank
        moved, kept = k.view_heading(
            bank.params, bank.state, bank.has_track, self._b, self._n,
            float(heading), float(low), float(high),
        )  # fmt: skip
        return float(kept) if moved else None
