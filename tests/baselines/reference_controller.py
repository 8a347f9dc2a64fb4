"""The pure-Python controller and tracker the compiled kernels must match bit for bit.

This is the implementation :class:`~formation_env.baselines.controller.FormationController`
and :class:`~formation_env.baselines.estimator.TargetTracker` had before they were
vectorised over teams and robots (see those modules for the maths; SI units: m,
rad, s). It is kept only as the tests' reference: one agent at a time, Python
floats, the same scalar operations in the same order as the numba kernels,
``math.hypot`` included (the kernels port CPython's algorithm for it).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Mapping
from math import hypot
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines.gains import ControllerGains
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.world.angles import wrap

__all__ = ["ReferenceController", "ReferenceTracker"]

_I = {name: layout.obs_index(name) for name in (f.name for f in layout.OBSERVATION)}
_EDGE = ("desired_separation", "desired_bearing", "has_target", "is_leader", "pan_min", "pan_max")
_N0 = 2
_MAX_TURN = 2.0  # rad/s: no robot turns faster; clips the turn rate's raw samples


class ReferenceTracker:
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
        return hypot(self.ux, self.uy)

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
        if hypot(rx, ry) > self.reset_distance:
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
        return hypot(dx, dy), wrap(math.atan2(dy, dx) - self.theta)

    def view_heading(self, heading: float, low: float, high: float) -> float | None:
        """``heading`` moved to keep the target's bearing within ``[low, high]``, or None.

        ``low`` and ``high`` bound the bearing from the heading (rad) at which the
        target stays in view (the window shrunk to its centre when ``low > high``).
        Returns None when ``heading`` already keeps it in view, or the estimate is
        missing or stale.
        """
        dx, dy = self.px - self.x, self.py - self.y
        if not self.has_track or self.stale or hypot(dx, dy) < 1e-3:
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


class ReferenceController:
    """Scripted separation-bearing control of every follower of ``env`` (see module docstring).

    Args:
        env: A ``formation_v0`` parallel env; only its agent names, ``options.dt``
            and ``options.dynamics`` are read, never its true state.
        gains: The gains (default :class:`ControllerGains`).
        **overrides: Fields of ``gains`` to replace, e.g. ``law="vtp"``.

    Raises:
        ScenarioError: A bad gain or an unknown field, named in the message.
    """

    def __init__(self, env: Any, gains: ControllerGains | None = None, **overrides: Any) -> None:
        gains = gains if gains is not None else ControllerGains()
        fields = {f.name for f in dataclasses.fields(ControllerGains)}
        for name in overrides:
            if name not in fields:
                raise ScenarioError(name, f"unknown gain; gains are {sorted(fields)}")
        self.gains: ControllerGains = dataclasses.replace(gains, **overrides)
        self.agents: list[str] = list(env.possible_agents)
        self.dt = float(env.options.dt)
        dynamics = env.options.dynamics
        self._max_speed = {a: float(dynamics[i].max_speed) for i, a in enumerate(self.agents)}
        self._max_turn = {a: float(dynamics[i].max_turn_rate) for i, a in enumerate(self.agents)}
        self._max_pan = {a: float(dynamics[i].max_pan_rate) for i, a in enumerate(self.agents)}
        self._reverse = dict(zip(self.agents, env.options.can_reverse, strict=True))
        self.reset()

    def reset(self) -> None:
        """Forget every estimate and odometry: call at the start of each episode."""
        g = self.gains
        self.trackers: dict[str, ReferenceTracker] = {
            a: ReferenceTracker(
                self.dt,
                g.alpha,
                g.beta,
                g.heading_speed,
                g.turn_smoothing,
                g.coast_time,
                g.stale_decay,
                g.reset_distance,
                g.course_alpha,
                g.course_beta,
                g.speed_smoothing,
                g.prior_speed,
            )
            for a in self.agents
        }
        self._edges: dict[str, tuple[float, ...]] = {}

    def act(
        self, observations: Mapping[str, np.ndarray], halted: Collection[str] = ()
    ) -> dict[str, np.ndarray]:
        """Actions for every agent in ``observations``; call once per env step.

        Args:
            observations: Each agent's observation vector (as the env returns them).
            halted: Robots told to stop and wait: they stand still but keep panning.

        Returns:
            Per agent a float32 ``(3,)`` action in [-1, 1]: forward, turn, pan rate.
        """
        return {
            agent: self._act(agent, np.asarray(obs, dtype=np.float64), agent in halted)
            for agent, obs in observations.items()
        }

    def _act(self, agent: str, o: npt.NDArray[np.float64], halted: bool) -> np.ndarray:
        tracker = self.trackers[agent]
        tracker.step(_finite(o[_I["speed"]]), _finite(o[_I["turn_rate"]]))
        edge = tuple(_finite(o[_I[name]]) for name in _EDGE)
        if self._edges.get(agent) != edge:
            self._edges[agent] = edge
            tracker.restart()
        if o[_I["is_leader"]] > 0.5 or o[_I["has_target"]] < 0.5:
            return np.zeros(3, dtype=np.float32)
        separation = _finite(o[_I["separation"]])
        if o[_I["detected"]] > 0.5 and separation > 0.0:
            tracker.update(separation, _finite(o[_I["bearing"]]))
        forward = turn = 0.0
        if tracker.has_track and not halted:
            forward, turn = self._drive(agent, tracker, o)
        pan = self._pan(agent, tracker, o, forward, turn)
        action: npt.NDArray[np.float32] = np.clip(
            np.array([forward, turn, pan], dtype=np.float32), -1.0, 1.0
        )
        return action

    def _drive(
        self, agent: str, t: ReferenceTracker, o: npt.NDArray[np.float64]
    ) -> tuple[float, float]:
        """Normalised forward and turn commands of the chosen law, saturated."""
        g = self.gains
        d = g.offset
        s_d, b_d = _finite(o[_I["desired_separation"]]), _finite(o[_I["desired_bearing"]])
        v_max, w_max = self._max_speed[agent], self._max_turn[agent]
        th_i, th_j = t.course, t.theta
        v_i, w_i = t.course_speed, t.course_rate
        if g.law == "align":
            v, w = self._align(t, o, s_d, b_d)
            low = -g.max_reverse * v_max if self._reverse[agent] else 0.0
            v = min(max(v, low), g.max_forward * v_max)
            w = min(max(w, -g.max_turn * w_max), g.max_turn * w_max)
            return v / v_max, w / w_max
        gx = -s_d * math.cos(b_d) + d  # goal of the off-axle point, target frame
        gy = -s_d * math.sin(b_d)
        qx = t.x + d * math.cos(th_j) - t.px  # off-axle point from the target
        qy = t.y + d * math.sin(th_j) - t.py
        if g.law == "l-psi":
            ell, l_d = hypot(qx, qy), hypot(gx, gy)
            psi = wrap(math.atan2(qy, qx) - th_i)
            psi_d = math.atan2(gy, gx)
            gamma = th_i + psi - th_j
            a = g.separation_gain * (l_d - ell) + v_i * math.cos(psi)
            b = g.bearing_gain * ell * wrap(psi_d - psi) - v_i * math.sin(psi) + ell * w_i
            v = a * math.cos(gamma) - b * math.sin(gamma)
            w = (a * math.sin(gamma) + b * math.cos(gamma)) / d
        else:
            c, s = math.cos(th_i), math.sin(th_i)
            rx, ry = c * gx - s * gy, s * gx + c * gy  # goal offset in the odometry frame
            fx = v_i * c - w_i * ry + g.vtp_gain * (rx - qx)
            fy = v_i * s + w_i * rx + g.vtp_gain * (ry - qy)
            v = math.cos(th_j) * fx + math.sin(th_j) * fy
            w = (-math.sin(th_j) * fx + math.cos(th_j) * fy) / d
        kept = t.view_heading(th_j + w * self.dt, *_window(o, g.view_margin))
        if kept is not None:
            w = w_i + g.heading_gain * wrap(kept - th_j)
        low, high = -g.max_reverse * v_max, g.max_forward * v_max
        if not self._reverse[agent]:  # it cannot reverse: it stands and turns
            low = 0.0
            if v < 0.0:
                v = 0.0
        scale = 1.0
        if v > high > 0.0:
            scale = high / v
        elif v < low < 0.0:
            scale = low / v
        elif not low <= v <= high:
            scale = 0.0
        if abs(w) * scale > g.max_turn * w_max:
            scale = g.max_turn * w_max / abs(w)
        return v * scale / v_max, w * scale / w_max

    def _align(
        self, t: ReferenceTracker, o: npt.NDArray[np.float64], s_d: float, b_d: float
    ) -> tuple[float, float]:
        """Unsaturated forward speed (m/s) and turn rate (rad/s) of the align law."""
        g = self.gains
        th_c, w_c, v_c = t.course, t.course_rate, t.course_speed
        c, s = math.cos(th_c), math.sin(th_c)
        cx, cy = -s_d * math.cos(b_d), -s_d * math.sin(b_d)  # goal from the target, course frame
        ex = t.px + c * cx - s * cy - t.x
        ey = t.py + s * cx + c * cy - t.y
        ux = v_c - w_c * cy + g.along_gain * (c * ex + s * ey)
        uy = w_c * cx + g.lateral_gain * (-s * ex + c * ey)
        dev = math.atan2(uy, max(abs(ux), g.min_speed))
        dev = min(max(dev, -g.max_deviation), g.max_deviation)
        goal = th_c + dev
        kept = t.view_heading(goal, *_window(o, g.view_margin))
        if kept is not None:
            goal = kept
        err = wrap(t.theta - th_c)
        v = ux * math.cos(err) + uy * math.sin(err)
        return v, w_c + g.heading_gain * wrap(goal - t.theta)

    def _pan(
        self,
        agent: str,
        t: ReferenceTracker,
        o: npt.NDArray[np.float64],
        forward: float,
        turn: float,
    ) -> float:
        """Normalised pan-rate command aiming the field of view's centre at the target."""
        pan = _finite(o[_I["pan"]])
        centre = 0.5 * (_finite(o[_I["fov_min"]]) + _finite(o[_I["fov_max"]]))
        if t.has_track and not t.stale:
            dt = self.dt
            w = turn * self._max_turn[agent]
            heading = t.theta + w * dt
            mid = t.theta + 0.5 * w * dt
            step = forward * self._max_speed[agent] * dt
            dx = t.px + t.ux * dt - (t.x + step * math.cos(mid))
            dy = t.py + t.uy * dt - (t.y + step * math.sin(mid))
            bearing = math.atan2(dy, dx) - heading
        else:
            bearing = _finite(o[_I["desired_bearing"]]) + wrap(t.heading - t.theta)
        rate = self.gains.pan_gain * wrap(bearing - pan - centre)
        low, high = _finite(o[_I["pan_min"]]), _finite(o[_I["pan_max"]])
        if low <= high:
            rate = (min(max(pan + rate * self.dt, low), high) - pan) / self.dt
        max_rate = self._max_pan[agent]
        return max(-1.0, min(1.0, rate / max_rate))


def _window(o: npt.NDArray[np.float64], margin: float) -> tuple[float, float]:
    """Bearings from the heading (rad) the sensor can see, ``margin`` inside the edges."""
    low = _finite(o[_I["pan_min"]]) + _finite(o[_I["fov_min"]]) + margin
    high = _finite(o[_I["pan_max"]]) + _finite(o[_I["fov_max"]]) - margin
    return low, high


def _finite(value: Any) -> float:
    """``value`` as a float, 0.0 when it is not finite (a defensive guard on observations)."""
    x = float(value)
    return x if math.isfinite(x) else 0.0
