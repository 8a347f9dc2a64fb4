"""Gains of the scripted follower controller (see :mod:`~formation_env.baselines.controller`).

Units are SI: metres, radians, seconds. :class:`ControllerGains` is shared by
:class:`~formation_env.baselines.controller.FormationController` and
:class:`~formation_env.baselines.batch_controller.BatchFormationController`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

from formation_env.errors import ScenarioError

__all__ = ["AVOIDANCE", "LAWS", "SWITCHES", "ControllerGains", "resolve_gains"]

LAWS: tuple[str, ...] = ("align", "l-psi", "vtp")
"""The control laws :class:`ControllerGains` accepts."""

SWITCHES: tuple[str, ...] = (
    "feed_forward",
    "formation_feedback",
    "turn_aware",
    "slot_heading",
    "dead_reckoning",
)
"""The formation aids, fields of :class:`ControllerGains` (all off by default)."""

AVOIDANCE = "avoidance"
"""The switch of the followers' collision avoidance (off by default).

Not one of :data:`SWITCHES`: it needs no messages; ``formation_aids=true``
switches it on with them (and ``avoid_robots``).
"""


@dataclass(frozen=True)
class ControllerGains:
    """Gains of the follower controller (defaults suit AIBO-like robots, 0.3 m/s).

    Attributes:
        law: ``"l-psi"`` (Desai et al. 2001), ``"vtp"`` (virtual target point) or
            ``"align"`` (course-frame alignment).
        separation_gain: ``a1`` of the l-psi law, 1/s.
        bearing_gain: ``a2`` of the l-psi law, 1/s.
        vtp_gain: ``k`` of the vtp law, 1/s.
        offset: ``d``, distance of the controlled point ahead of the centre, m (> 0).
        pan_gain: Pan-rate gain, 1/s.
        max_forward: Largest forward speed, as a fraction of the robot's max speed.
        max_reverse: Largest backward speed, as a fraction of the robot's max
            speed; 0 for a robot whose type says ``reverse: false``, whatever
            this says.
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
        feed_forward: Formation aid (off: the thesis's controller): the leader
            broadcasts its heading, speed and turn rate every step and the
            followers use them as their target's course (see
            :mod:`~formation_env.baselines.aids`).
        feed_timeout: Seconds a leader message stays usable beyond the
            channel latency; older, a follower falls back to its own estimate, s.
        formation_feedback: Formation aid: followers report their lag and the
            leader slows down while they lag.
        lag_tolerance: Lag (m) the leader ignores.
        lag_span: Lag beyond ``lag_tolerance`` at which the leader is slowest, m.
        min_leader_speed: Slowest leader, as a fraction of the course speed, in [0, 1].
        leader_rate: Fastest change of the leader's speed fraction, 1/s.
        lag_along: Followers report how far behind their slots they are along
            the course instead of their distance from them.

        turn_aware: Formation aid: with a fresh leader message, the tracker
            predicts the target along the formation's arc (its velocity turns
            at the leader's turn rate) and the slot turns with the formation
            (the target's speed and lateral speed of a rigid turn).
        slot_heading: Formation aid: with a fresh leader message, the point the
            law steers (``offset`` ahead of the centre) aims where it is when
            the robot heads along its own circle of the rigid turn, so the
            centre itself reaches the slot.
        dead_reckoning: Formation aid: the leader also broadcasts its
            odometry position; with a fresh message, a follower whose target
            has been lost for ``coast_time`` (or is new and unseen) puts its
            estimate where the leader's pose and the formation's shape say,
            instead of letting it go stale: it keeps driving to its slot and
            aiming its sensor there.
        avoidance: Followers keep off obstacles and walls with a control
            barrier on the proximity reading (the observation's
            ``obstacle_gap``): the speed towards the nearest obstacle may not
            exceed ``avoid_rate (gap - avoid_margin)``; a command that
            would is turned along the obstacle instead, so the robot slides
            past (:mod:`~formation_env.baselines.kernels`).
            Commands within the barriers pass unchanged, so the formation
            law decides everywhere but close to contact.
        avoid_robots: The barrier keeps off other robots too: towards the
            nearest one the forward speed is cut, never reversed (each of two
            robots closing in yields). Off by default, on in the
            ``formation_aids`` bundle; the staircases, whose slots touch,
            keep better connected without it, at the price of contacts.
        avoid_margin: Gap the barrier keeps, m.
        avoid_rate: Fastest closing speed per metre of gap above the margin, 1/s.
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
    feed_forward: bool = False
    feed_timeout: float = 0.5
    formation_feedback: bool = False
    lag_tolerance: float = 0.1
    lag_span: float = 0.15
    min_leader_speed: float = 0.4
    leader_rate: float = 0.5
    lag_along: bool = False
    turn_aware: bool = False
    slot_heading: bool = False
    dead_reckoning: bool = False
    avoidance: bool = False
    avoid_robots: bool = False
    avoid_margin: float = 0.01
    avoid_rate: float = 3.0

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
            "feed_timeout": (0.0, True, math.inf, False),
            "lag_tolerance": (0.0, True, math.inf, False),
            "lag_span": (0.0, False, math.inf, False),
            "min_leader_speed": (0.0, True, 1.0, True),
            "leader_rate": (0.0, False, math.inf, False),
            "avoid_margin": (0.0, True, math.inf, False),
            "avoid_rate": (0.0, False, math.inf, False),
        }
        for name in (*SWITCHES, "lag_along", AVOIDANCE, "avoid_robots"):
            if not isinstance(getattr(self, name), bool):
                raise ScenarioError(name, f"expected true or false, got {getattr(self, name)!r}")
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


def resolve_gains(gains: ControllerGains | None, overrides: dict[str, Any]) -> ControllerGains:
    """``gains`` (default :class:`ControllerGains`) with the fields in ``overrides`` replaced.

    Raises:
        ScenarioError: A bad gain or an unknown field, named in the message.
    """
    gains = gains if gains is not None else ControllerGains()
    fields = {f.name for f in dataclasses.fields(ControllerGains)}
    for name in overrides:
        if name not in fields:
            raise ScenarioError(name, f"unknown gain; gains are {sorted(fields)}")
    return dataclasses.replace(gains, **overrides)
