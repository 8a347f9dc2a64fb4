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
"""

from __future__ import annotations

import math

from formation_env.world.angles import wrap

__all__ = ["TargetTracker"]

_N0 = 2
_MAX_TURN = 2.0  # rad/s: no robot turns faster; clips the turn rate's raw samples


class TargetTracker:
    """One follower's odometry and its estimate of its target's motion (see module docstring).

    Attributes:
        x: Own position in the odometry frame, m.
        y: Own position in the odometry frame, m.
        theta: Own heading in the odometry frame, rad.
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
        self.dt = dt
        self.alpha = alpha
        self.beta = beta
        self.heading_speed = heading_speed
        self.turn_smoothing = turn_smoothing
        self.coast_time = coast_time
        self.stale_decay = stale_decay
        self.reset_distance = reset_distance
        self.course_alpha = course_alpha
        self.course_beta = course_beta
        self.speed_smoothing = speed_smoothing
        self.prior_speed = prior_speed
        self.x = self.y = self.theta = 0.0
        self.speed = 0.0
        self.restart()

    def restart(self) -> None:
        """Forget the target estimate (keep the odometry): a new edge or episode."""
        self.has_track = False
        self.px = self.py = self.ux = self.uy = 0.0
        self.heading = self.course = self.theta
        self.turn_rate = self.course_rate = 0.0
        self.course_speed = self.speed
        self.lost_time = 0.0
        self.updates = 0

    @property
    def stale(self) -> bool:
        """Whether the estimate has gone without a detection for longer than ``coast_time``."""
        return self.lost_time > self.coast_time

    @property
    def target_speed(self) -> float:
        """Estimated forward speed of the target, m/s."""
        return math.hypot(self.ux, self.uy)

    def step(self, speed: float, turn_rate: float) -> None:
        """Advance the odometry by one step at the observed ``speed`` and ``turn_rate``."""
        dt = self.dt
        mid = self.theta + 0.5 * turn_rate * dt
        self.x += speed * dt * math.cos(mid)
        self.y += speed * dt * math.sin(mid)
        self.theta = wrap(self.theta + turn_rate * dt)
        self.speed = speed
        if not self.has_track:
            self.heading = self.course = self.theta
            self.course_speed = speed
            return
        self.px += self.ux * dt
        self.py += self.uy * dt
        self.course = wrap(self.course + self.course_rate * dt)
        self.lost_time += dt
        if self.stale:
            fade = math.exp(-dt / self.stale_decay)
            self.ux *= fade
            self.uy *= fade
            self.course_rate *= fade
            self.course_speed *= fade

    def update(self, separation: float, bearing: float) -> None:
        """Correct the estimate with a detection (separation m, bearing rad from the heading)."""
        angle = self.theta + bearing
        zx = self.x + separation * math.cos(angle)
        zy = self.y + separation * math.sin(angle)
        self.lost_time = 0.0
        if not self.has_track:
            self.has_track = True
            self.px, self.py = zx, zy
            speed = self.speed if abs(self.speed) > self.heading_speed else self.prior_speed
            self.ux = speed * math.cos(self.theta)
            self.uy = speed * math.sin(self.theta)
            self.heading = self.course = self.theta
            self.turn_rate = self.course_rate = 0.0
            self.course_speed = speed
            self.updates = 1
            return
        rx, ry = zx - self.px, zy - self.py
        if math.hypot(rx, ry) > self.reset_distance:
            self.px, self.py = zx, zy
            return
        self.updates += 1
        n = self.updates + _N0
        alpha = max(self.alpha, 2.0 * (2 * n - 1) / (n * (n + 1)))
        beta = max(self.beta, 6.0 / (n * (n + 1)))
        gain = beta / self.dt
        self.px += alpha * rx
        self.py += alpha * ry
        self.ux += gain * rx
        self.uy += gain * ry
        if beta <= 3.0 * self.beta:  # the velocity has settled enough to give a heading
            self._turn()

    def _turn(self) -> None:
        speed = self.target_speed
        self.course_speed += self.speed_smoothing * (speed - self.course_speed)
        if speed <= self.heading_speed:
            self.turn_rate *= 1.0 - self.turn_smoothing
            self.course_rate *= 1.0 - self.turn_smoothing
            return
        heading = math.atan2(self.uy, self.ux)
        raw = wrap(heading - self.heading) / self.dt
        raw = max(-_MAX_TURN, min(_MAX_TURN, raw))
        self.turn_rate += self.turn_smoothing * (raw - self.turn_rate)
        self.heading = heading
        r = wrap(heading - self.course)
        self.course = wrap(self.course + self.course_alpha * r)
        rate = self.course_rate + self.course_beta / self.dt * r
        self.course_rate = max(-_MAX_TURN, min(_MAX_TURN, rate))

    def relative(self) -> tuple[float, float]:
        """Estimated separation (m) and bearing from the own heading (rad) of the target."""
        dx, dy = self.px - self.x, self.py - self.y
        return math.hypot(dx, dy), wrap(math.atan2(dy, dx) - self.theta)

    def view_heading(self, heading: float, low: float, high: float) -> float | None:
        """``heading`` moved to keep the target's bearing within ``[low, high]``, or None.

        ``low`` and ``high`` bound the bearing from the heading (rad) at which the
        target stays in view (the window shrunk to its centre when ``low > high``).
        Returns None when ``heading`` already keeps it in view, or the estimate is
        missing or stale.
        """
        dx, dy = self.px - self.x, self.py - self.y
        if not self.has_track or self.stale or math.hypot(dx, dy) < 1e-3:
            return None
        if low > high:
            low = high = 0.5 * (low + high)
        if high - low >= 2.0 * math.pi:
            return None
        phi = math.atan2(dy, dx)
        centre, half = 0.5 * (low + high), 0.5 * (high - low)
        offset = wrap(wrap(phi - heading) - centre)
        if abs(offset) <= half:
            return None
        return wrap(phi - centre - math.copysign(half, offset))
