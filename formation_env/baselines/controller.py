r"""Scripted separation-bearing control of every follower, from its own sensor only.

Each follower ``j`` keeps the separation and bearing its edge prescribes to its
target ``i`` (thesis Section 3.2 uses separation-bearing control), using only
its own observation vector; the target's motion comes from a
:class:`~formation_env.baselines.estimator.TargetTracker` (odometry plus an
alpha-beta filter). Units are SI: metres, radians, seconds.

**Goal.** The edge gives the desired separation ``s_d`` and the bearing ``b_d``
of the target seen from the follower, in the formation frame (the leader's
heading, taken to be the target's heading ``theta_i``). The follower's centre
belongs at ``c = -s_d (cos b_d, sin b_d)`` from the target in that frame; its
off-axle point, ``d`` metres ahead of the centre, at ``c + (d, 0)``.

**l-psi law** (Desai, Ostrowski and Kumar 2001, "Modeling and control of
formations of nonholonomic mobile robots", IEEE Trans. Robotics and Automation
17(6)). With ``l``, ``psi`` the distance and bearing of the off-axle point from
the target (``psi`` in the target's frame), ``gamma = theta_i + psi - theta_j``,

    l_dot   = v_j cos(gamma) - v_i cos(psi) + d w_j sin(gamma)
    psi_dot = (v_i sin(psi) - v_j sin(gamma) + d w_j cos(gamma) - l w_i) / l

and setting ``l_dot = a1 (l_d - l)``, ``psi_dot = a2 (psi_d - psi)`` gives the
non-singular form (``l_d = |c + (d, 0)|``, ``psi_d = atan2`` of it):

    A   = a1 (l_d - l) + v_i cos(psi)
    B   = a2 l (psi_d - psi) - v_i sin(psi) + l w_i
    v_j = A cos(gamma) - B sin(gamma)
    w_j = (A sin(gamma) + B cos(gamma)) / d

**vtp law** (virtual target point). The off-axle point ``q`` chases
``q* = p_i + R(theta_i) (c + (d, 0))`` with the target's velocity as
feed-forward: ``q*_dot = v_i (cos theta_i, sin theta_i) + w_i J R(theta_i) (c + (d, 0))``
(``J`` turns by +90 degrees), ``q_dot = q*_dot + k (q* - q)``, and
``v_j = cos(theta_j) q_dot_x + sin(theta_j) q_dot_y``,
``w_j = (-sin(theta_j) q_dot_x + cos(theta_j) q_dot_y) / d``.

**Course.** Both laws above use the tracker's *course* (smoothed heading
``theta_c``, turn rate ``omega_c`` and speed ``v_c``, see the estimator) as
``theta_i``, ``w_i`` and ``v_i``: the raw heading is too noisy for narrow sensors.

**align law.** The centre chases ``g = p_i + R(theta_c) c``. With the error
``(e_x, e_y) = R(-theta_c) (g - p_j)`` in the course frame, the wanted velocity is
``u = (v_c - omega_c c_y + k_x e_x, omega_c c_x + k_y e_y)``; the heading goal is
``theta_c + clip(atan2(u_y, max(|u_x|, v_0)), +-max_deviation)`` (view kept, below),
``w_j = omega_c + k_theta wrap(goal - theta_j)`` and ``v_j`` the projection of
``R(theta_c) u`` on the own heading; both are clipped separately.

**View keeping.** The target stays in view while its bearing from the heading
lies in ``[pan_min + fov_min + m, pan_max + fov_max - m]`` (``m = view_margin``,
rad). If the heading the law steers to (``theta_j + w_j dt``) would put the
predicted target outside, the heading is moved to the window's nearest edge and
``w_j = omega_c + k_theta wrap(kept - theta_j)``: keeping the target in view
matters more than position accuracy.

**Saturation.** ``v_j`` and ``w_j`` are scaled down *together* (the ratio
``v/w``, hence the path's curvature, is kept) until ``v_j`` lies within
``[-max_reverse, max_forward] * max_speed`` and ``|w_j|`` within
``max_turn * max_turn_rate``; the action is their ratio to the robot's limits.

**Pan.** The centre of the field of view (``pan + (fov_min + fov_max) / 2``)
is aimed at the target's bearing predicted for the next step:
``rate = pan_gain * wrap(bearing - centre)``, limited to the head's pan rate
and so that the pan stays within ``[pan_min, pan_max]``.

**Without a fresh estimate.** A new track of a standing follower (the
episode's start) assumes the target moves at ``prior_speed`` (m/s) along the
follower's heading, the formation's heading at the start; the filter then
corrects it. Before the first detection of its target the
follower stands still and looks where its edge says the target should be:
bearing ``b_d`` from its heading (its heading taken as the formation's).
Losing its target, it drives on by the predicted estimate (dead reckoning)
and pans at the predicted bearing; after ``coast_time`` seconds the estimate
is stale: the estimated target slows down (time constant ``stale_decay``), so
the follower does too, and the pan turns to the edge's bearing
``b_d + theta_i - theta_j``. A change of the edge (the desired separation,
bearing, target flag or sensor limits in the observation) restarts the estimate.
Halted robots get zero forward speed and turn rate but keep panning; the
leader (and any robot without a target) gets zeros.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines.estimator import TargetTracker
from formation_env.envs import layout
from formation_env.errors import ScenarioError
from formation_env.world.angles import wrap

__all__ = ["LAWS", "ControllerGains", "FormationController"]

LAWS: tuple[str, ...] = ("align", "l-psi", "vtp")
"""The control laws :class:`ControllerGains` accepts."""

_I = {name: layout.obs_index(name) for name in (f.name for f in layout.OBSERVATION)}
_EDGE = ("desired_separation", "desired_bearing", "has_target", "is_leader", "pan_min", "pan_max")


@dataclass(frozen=True)
class ControllerGains:
    """Gains of :class:`FormationController` (defaults suit AIBO-like robots, 0.3 m/s).

    Attributes:
        law: ``"l-psi"`` (Desai et al. 2001) or ``"vtp"`` (virtual target point).
        separation_gain: ``a1`` of the l-psi law, 1/s.
        bearing_gain: ``a2`` of the l-psi law, 1/s.
        vtp_gain: ``k`` of the vtp law, 1/s.
        offset: ``d``, distance of the controlled point ahead of the centre, m (> 0).
        pan_gain: Pan-rate gain, 1/s.
        max_forward: Largest forward speed, as a fraction of the robot's max speed.
        max_reverse: Largest backward speed, as a fraction of the robot's max speed.
        max_turn: Largest turn rate, as a fraction of the robot's max turn rate.
        alpha: Position gain of the alpha-beta filter, in (0, 1].
        beta: Velocity gain of the alpha-beta filter, in (0, 2).
        heading_speed: Estimated target speed below which its heading is held, m/s.
        turn_smoothing: Smoothing constant of the target's turn rate, in (0, 1].
        coast_time: Seconds without a detection after which the estimate is stale.
        stale_decay: Time constant of the stale estimate's slowing down, s.
        reset_distance: Filter residual that restarts the position estimate, m.
        course_alpha: Angle gain of the course (smoothed target heading) filter, in (0, 1].
        course_beta: Rate gain of the course filter, in [0, 1).
        speed_smoothing: Smoothing constant of the course speed, in (0, 1].
        along_gain: ``k_x`` of the align law, 1/s.
        lateral_gain: ``k_y`` of the align law, 1/s.
        heading_gain: ``k_theta`` of the align law and of view keeping, 1/s.
        max_deviation: Largest heading deviation from the course in the align law, rad.
        view_margin: Margin kept inside the reachable view window's edges, rad.
        min_speed: Speed floor ``v_0`` of the align law's steering angle, m/s.
        prior_speed: Speed given to a new track while the follower stands still, m/s.
    """

    law: str = "l-psi"
    separation_gain: float = 1.0
    bearing_gain: float = 1.0
    vtp_gain: float = 1.0
    offset: float = 0.12
    pan_gain: float = 6.0
    max_forward: float = 1.0
    max_reverse: float = 0.5
    max_turn: float = 1.0
    alpha: float = 0.15
    beta: float = 0.03
    heading_speed: float = 0.04
    turn_smoothing: float = 0.15
    coast_time: float = 2.0
    stale_decay: float = 1.0
    reset_distance: float = 0.4
    course_alpha: float = 0.15
    course_beta: float = 0.01
    speed_smoothing: float = 0.05
    along_gain: float = 1.0
    lateral_gain: float = 1.0
    heading_gain: float = 2.0
    max_deviation: float = 0.35
    view_margin: float = 0.12
    min_speed: float = 0.05
    prior_speed: float = 0.12

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ScenarioError("law", f"must be one of {list(LAWS)}, got {self.law!r}")
        bounds: dict[str, tuple[float, bool, float, bool]] = {  # low, closed, high, closed
            "separation_gain": (0.0, False, math.inf, False),
            "bearing_gain": (0.0, False, math.inf, False),
            "vtp_gain": (0.0, False, math.inf, False),
            "offset": (0.0, False, math.inf, False),
            "pan_gain": (0.0, False, math.inf, False),
            "max_forward": (0.0, False, 1.0, True),
            "max_reverse": (0.0, True, 1.0, True),
            "max_turn": (0.0, False, 1.0, True),
            "alpha": (0.0, False, 1.0, True),
            "beta": (0.0, False, 2.0, False),
            "heading_speed": (0.0, False, math.inf, False),
            "turn_smoothing": (0.0, False, 1.0, True),
            "coast_time": (0.0, False, math.inf, False),
            "stale_decay": (0.0, False, math.inf, False),
            "reset_distance": (0.0, False, math.inf, False),
            "course_alpha": (0.0, False, 1.0, True),
            "course_beta": (0.0, True, 1.0, False),
            "speed_smoothing": (0.0, False, 1.0, True),
            "along_gain": (0.0, False, math.inf, False),
            "lateral_gain": (0.0, False, math.inf, False),
            "heading_gain": (0.0, False, math.inf, False),
            "max_deviation": (0.0, False, math.pi / 2, False),
            "view_margin": (0.0, True, math.inf, False),
            "min_speed": (0.0, False, math.inf, False),
            "prior_speed": (0.0, True, math.inf, False),
        }
        for name, (low, low_closed, high, high_closed) in bounds.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ScenarioError(name, f"expected a number, got {value!r}")
            if not math.isfinite(value):
                raise ScenarioError(name, f"must be finite, got {value!r}")
            if value < low or (value == low and not low_closed):
                raise ScenarioError(
                    name, f"must be {'>=' if low_closed else '>'} {low:g}, got {value!r}"
                )
            if value > high or (value == high and not high_closed):
                raise ScenarioError(
                    name, f"must be {'<=' if high_closed else '<'} {high:g}, got {value!r}"
                )


class FormationController:
    """Scripted separation-bearing control of every follower of ``env`` (see module docstring).

    Args:
        env: A ``formation_v0`` parallel env; only its agent names, ``options.dt``
            and ``options.dynamics`` are read, never its true state.
        gains: The gains (default :class:`ControllerGains`).
        **overrides: Fields of ``gains`` to replace, e.g. ``law="vtp"``.

    Raises:
        ScenarioError: A bad gain or an unknown field, named in the message.

    Example:
        >>> import formation_env
        >>> env = formation_env.parallel_env("aibo-diamond", course="straight-6m")
        >>> controller = FormationController(env, law="vtp")
        >>> obs, _ = env.reset(seed=0)
        >>> controller.reset()
        >>> actions = controller.act(obs)
        >>> actions[env.leader].tolist(), actions["Ubu"].dtype, actions["Ubu"].shape
        ([0.0, 0.0, 0.0], dtype('float32'), (3,))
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
        self.reset()

    def reset(self) -> None:
        """Forget every estimate and odometry: call at the start of each episode."""
        g = self.gains
        self.trackers: dict[str, TargetTracker] = {
            a: TargetTracker(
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
        self, agent: str, t: TargetTracker, o: npt.NDArray[np.float64]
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
            v = min(max(v, -g.max_reverse * v_max), g.max_forward * v_max)
            w = min(max(w, -g.max_turn * w_max), g.max_turn * w_max)
            return v / v_max, w / w_max
        gx = -s_d * math.cos(b_d) + d  # goal of the off-axle point, target frame
        gy = -s_d * math.sin(b_d)
        qx = t.x + d * math.cos(th_j) - t.px  # off-axle point from the target
        qy = t.y + d * math.sin(th_j) - t.py
        if g.law == "l-psi":
            ell, l_d = math.hypot(qx, qy), math.hypot(gx, gy)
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
        self, t: TargetTracker, o: npt.NDArray[np.float64], s_d: float, b_d: float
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
        t: TargetTracker,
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
