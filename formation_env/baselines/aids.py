r"""Formation aids of the scripted baseline: leader feed-forward, feedback, turn-aware slots.

The thesis's followers know the formation's motion only from their own
target readings (:mod:`~formation_env.baselines.estimator`), so errors
compound down a long chain of targets. :class:`FormationAids` adds what
formation controllers in the literature use, each behind a switch of
:class:`~formation_env.baselines.gains.ControllerGains` (all off by default:
then nothing here runs and the baseline is the thesis's). Units: m, rad, s.

**Messages.** Every step the leader (the robot whose observation says it
leads) broadcasts a :class:`LeaderState` over the env's channel (its loss and
latency apply), and with formation feedback every follower broadcasts a
:class:`LagReport`. :meth:`FormationAids.exchange` reads each robot's inbox
once a step and dispatches by payload type; everything else is the
switching protocol's, handed to it (``SwitchingProtocol.step(inboxes=...)``),
so neither steals the other's messages.

**Leader feed-forward** (``feed_forward``). The leader's state comes from its
own odometry: its heading change since the start ``h`` (rad), its speed
``v_L`` (m/s) and turn rate ``w_L`` (rad/s) as it observes them. All robots
start facing the formation's heading, so ``h`` is the formation's heading in
every follower's own odometry frame too. A message ``a`` steps old (the
channel's latency plus one, at least) gives the formation heading
``theta_F = h + w_L a dt`` and turn rate ``w_L``; in a rigid formation every
robot has them, whichever robot it follows. A follower's law then assumes its
target moves on course ``theta_F`` at turn rate ``w_L`` and at the rigid
formation's speed along it, ``v_L - w_L dy``, where ``(dx, dy)`` is the
target's place relative to the leader in the formation frame (its own place
relative to the leader, from the formation's shape, plus its edge's
``s_d (cos b_d, sin b_d)``). A message older than ``latency + 1`` steps plus
``feed_timeout`` seconds is not used: the follower falls back to its own
estimate (the tracker's course, which keeps running meanwhile). A follower
with a usable message but no fresh estimate of its target (before its first
detection, after a new edge, or ``coast_time`` after its last detection)
turns in place to ``theta_F``
(``heading_gain``), where its edge's bearing ``b_d`` points its sensor at the
target, instead of standing still.

**Turn-aware slot** (``turn_aware``, with a usable message). The slot turns
with the formation: the law is also told the target's velocity across the
course, ``w_L dx`` (a target behind the leader swings outwards in a turn),
and the tracker predicts the target on an arc: before each step its velocity
estimate turns by ``w_L dt``, so between readings the predicted target (and
the slot, drawn from it along ``theta_F``) follows the curved path instead
of the straight line ahead.

**Slot heading** (``slot_heading``, with a usable message). In a rigid turn
a robot at ``(ox, oy)`` from the leader (formation frame) drives along its
circle, heading ``theta_F + tilt`` with ``tilt = atan2(w_L ox, v_L - w_L oy)``,
not along ``theta_F``. The laws that steer a point ``d`` ahead of the centre
(l-psi, vtp) then aim that point at ``d (cos tilt, sin tilt)`` from the slot,
so the centre itself lands on the slot. The tilt is kept within +-90 degrees
and where the target (at bearing ``b_d - tilt`` then) stays in the sensor's
reachable window, ``view_margin`` inside its edges.

**Dead reckoning** (``dead_reckoning``, with a usable message). A follower
that has lost its target keeps its estimate for ``coast_time`` and then,
without this aid, lets it go stale (it slows to a stop) and turns in place.
With it the leader's message also carries its position ``(x_L, y_L)`` from
its own odometry. All robots start facing the formation's heading, so in
follower ``i``'s odometry frame the leader stands at
``s_L - s_i + (x_L, y_L)`` (``s`` the formation's positions), moved on by
``v_L a dt`` along ``h`` for the message's age, and the target at that plus
``R(theta_F) (dx, dy)``, moving with the rigid formation's velocity
(``v_L - w_L dy`` along ``theta_F``, ``w_L dx`` across it with
``turn_aware``). Once a follower's detection is ``coast_time`` old, or it has
a new target it has not seen yet, its estimate is put there every step and
never goes stale while messages come: the follower keeps driving to its slot
and keeps its sensor aimed where the target most likely is (it fell behind
giving way to an obstacle, or a fault hid the target). A detection corrects
the estimate as always.

**Formation feedback** (``formation_feedback``). Each follower reports its
lag: how far it is from its slot as it estimates it,
``lag = |p_i + R(theta) c - p_j|`` with ``p_i`` its estimate of its target,
``p_j`` itself, ``c = -s_d (cos b_d, sin b_d)`` and ``theta`` the course it
uses (m; zero without a track); with ``lag_along`` only how far the slot lies
ahead along the course, ``(p_i + R(theta) c - p_j) . (cos theta, sin theta)``
(a robot beside its slot needs the formation to move on to get there). The
leader takes the largest fresh report ``L`` and aims at the speed fraction
``1 - (1 - min_leader_speed) * clip((L - lag_tolerance) / lag_span, 0, 1)``.
It moves its fraction there by at most ``leader_rate * dt`` a step; the env
then drives it at that fraction of its course speed
(:meth:`~formation_env.core.team.TeamControls.set_leader_speed`). No lag
above the tolerance, no slowdown. The episode's ``leader_slowdown`` metric is
the mean fraction of course speed lost (:mod:`~formation_env.baselines.episode`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from formation_env.baselines import kernels as k
from formation_env.baselines import tracker_kernels as tk
from formation_env.baselines.batch_controller import BatchFormationController
from formation_env.baselines.gains import SWITCHES, ControllerGains
from formation_env.envs import layout
from formation_env.world.angles import wrap
from formation_env.world.channel import Message

__all__ = ["FormationAids", "LagReport", "LeaderState", "aids_on", "switches_on", "uses_feed"]

Floats = npt.NDArray[np.float64]

_IS_LEADER = layout.obs_index("is_leader")
_DETECTED = layout.obs_index("detected")
_HAS_TARGET = layout.obs_index("has_target")
_SPEED = layout.obs_index("speed")
_TURN_RATE = layout.obs_index("turn_rate")
_INBOX = layout.obs_index("inbox")
_SD = layout.obs_index("desired_separation")
_PAN_MIN, _PAN_MAX = layout.obs_index("pan_min"), layout.obs_index("pan_max")
_FOV_MIN, _FOV_MAX = layout.obs_index("fov_min"), layout.obs_index("fov_max")
_HALF_PI = 0.5 * math.pi
_BD = layout.obs_index("desired_bearing")


@dataclass(frozen=True)
class LeaderState:
    """What the leader broadcasts every step (from its own odometry).

    Attributes:
        heading: Heading change since the episode's start, rad.
        speed: Forward speed, m/s.
        turn_rate: Turn rate, rad/s.
        x: Distance moved along the formation's start heading since the start, m.
        y: Distance moved to the left of it, m.
    """

    heading: float
    speed: float
    turn_rate: float
    x: float = 0.0
    y: float = 0.0


@dataclass(frozen=True)
class LagReport:
    """A follower's distance from its slot (as it estimates it), m."""

    lag: float


def switches_on(gains: ControllerGains) -> list[str]:
    """The formation aids switched on in ``gains``, in :data:`SWITCHES` order."""
    return [name for name in SWITCHES if getattr(gains, name)]


def uses_feed(gains: ControllerGains) -> bool:
    """Whether an aid of ``gains`` needs the leader's broadcast state (all but the feedback)."""
    return gains.feed_forward or gains.turn_aware or gains.slot_heading or gains.dead_reckoning


def aids_on(gains: ControllerGains) -> bool:
    """Whether any formation aid of ``gains`` is switched on."""
    return bool(switches_on(gains))


class FormationAids:
    """The formation aids of one team, next to its controller (see the module docstring).

    Args:
        env: The ``formation_v0`` parallel env, or a team of a batch
            (:class:`~formation_env.core.team.TeamView`): its channel, shape
            and leader speed.
        controller: The controller: its gains and tracker bank.
        team: The team's row in the controller's bank (0 for a single env).
        feed: ``(1, N, NUM_FEED)`` array the feed rows are written to (a
            view of a batch's feed); default its own.

    Raises:
        ValueError: ``feed`` has the wrong shape.

    Attributes:
        slowdowns: Sum over the steps of ``1 - `` the leader's speed fraction.
    """

    def __init__(
        self,
        env: Any,
        controller: BatchFormationController,
        team: int = 0,
        feed: Floats | None = None,
    ) -> None:
        self.env = env
        self.team = team
        self.gains = controller.gains
        self.bank = controller.bank
        self.agents: list[str] = list(controller.agents)
        self.dt = float(controller.dt)
        n = len(self.agents)
        self._index = {a: i for i, a in enumerate(self.agents)}
        self._shape = np.asarray(env.formation_positions, dtype=np.float64).reshape(n, 2)
        self._fresh_steps = env.options.channel.latency + 1 + self.gains.feed_timeout / self.dt
        self.feed: Floats = np.zeros((1, n, k.NUM_FEED)) if feed is None else feed
        if self.feed.shape != (1, n, k.NUM_FEED):
            raise ValueError(f"feed must have shape {(1, n, k.NUM_FEED)}, got {self.feed.shape}")
        self.reset()

    def reset(self) -> None:
        """Forget messages and lags: call at the start of each episode."""
        n = len(self.agents)
        self._step = 0
        self._leader = np.zeros((n, 7))  # per receiver: sent step, sender, h, v, w, x, y
        self._leader[:, 0] = -math.inf
        self._lags = np.full((n, 2), -math.inf)  # per sender: sent step, lag (m)
        self.scale = 1.0
        self.feed[:] = 0.0
        self.lags = np.zeros(n)

    def exchange(self, observations: Mapping[str, np.ndarray]) -> dict[str, list[Message]]:
        """Read every robot's inbox once; keep the aids' messages, return the others by robot."""
        others: dict[str, list[Message]] = {}
        for name, row in observations.items():
            if row[_INBOX] <= 0:
                continue
            i = self._index[name]
            rest = others.setdefault(name, [])
            for m in self.env.receive(name):
                p = m.payload
                if isinstance(p, LeaderState):
                    if m.sent_step >= self._leader[i, 0]:
                        sender = self._index[m.sender]
                        self._leader[i] = (
                            m.sent_step, sender, p.heading, p.speed, p.turn_rate, p.x, p.y
                        )  # fmt: skip
                elif isinstance(p, LagReport):
                    j = self._index[m.sender]
                    if m.sent_step >= self._lags[j, 0]:
                        self._lags[j] = (m.sent_step, p.lag)
                else:
                    rest.append(m)
        return others

    def prepare(self, observations: Mapping[str, np.ndarray]) -> Floats | None:
        """This step's feed rows for the controller (``None``: feed-forward off).

        With ``turn_aware`` it also turns each usable tracker's velocity by
        ``w_L dt`` (the arc prediction of the coming step).
        """
        g = self.gains
        if not uses_feed(g):
            return None
        feed = self.feed
        feed[:] = 0.0
        lead = self._leader
        age = self._step - lead[:, 0]
        for name, row in observations.items():
            i = self._index[name]
            if row[_HAS_TARGET] < 0.5 or row[_IS_LEADER] > 0.5 or not age[i] <= self._fresh_steps:
                continue
            sender = int(lead[i, 1])
            h, v, w = lead[i, 2], lead[i, 3], lead[i, 4]
            s_d, b_d = float(row[_SD]), float(row[_BD])
            dx = self._shape[i, 0] - self._shape[sender, 0] + s_d * math.cos(b_d)
            dy = self._shape[i, 1] - self._shape[sender, 1] + s_d * math.sin(b_d)
            feed[0, i] = (1.0, wrap(h + w * age[i] * self.dt), w, v - w * dy, 0.0, 0.0)
            if g.turn_aware:
                feed[0, i, k.F_LATERAL] = w * dx
            if g.slot_heading:
                ox = self._shape[i, 0] - self._shape[sender, 0]  # own slot from the leader
                oy = self._shape[i, 1] - self._shape[sender, 1]
                tilt = math.atan2(w * ox, v - w * oy) if v > 1e-3 else 0.0
                # ... no further than keeps the target (at b_d - tilt) in the sensor's window
                low = row[_PAN_MIN] + row[_FOV_MIN] + g.view_margin
                high = row[_PAN_MAX] + row[_FOV_MAX] - g.view_margin
                if low <= high:
                    tilt = min(b_d - low, max(b_d - high, tilt))
                feed[0, i, k.F_TILT] = min(_HALF_PI, max(-_HALF_PI, tilt))
            if g.turn_aware and self.bank.has_track[self.team, i]:
                r = self.bank.state[self.team, i]
                c, s = math.cos(w * self.dt), math.sin(w * self.dt)
                r[tk.UX], r[tk.UY] = c * r[tk.UX] - s * r[tk.UY], s * r[tk.UX] + c * r[tk.UY]
            if g.dead_reckoning and row[_DETECTED] < 0.5:
                self._reckon(i, sender, lead[i], age[i], dx, dy)
        return feed

    def _reckon(self, i: int, leader: int, lead: Floats, age: float, dx: float, dy: float) -> None:
        """Put follower ``i``'s lost target where the leader's pose says it is (see above)."""
        t, g, f = self.team, self.gains, self.feed[0, i]
        hold = g.coast_time - 2.0 * self.dt
        r = self.bank.state[t, i]
        if self.bank.has_track[t, i] and not r[tk.LOST_TIME] > hold:
            return
        r[tk.PX], r[tk.PY], r[tk.UX], r[tk.UY] = self.predicted(i, leader, lead, age, dx, dy)
        r[tk.LOST_TIME] = hold
        if not self.bank.has_track[t, i]:  # a new edge: start the track here
            r[tk.HEADING] = r[tk.COURSE] = f[k.F_HEADING]
            r[tk.COURSE_SPEED] = f[k.F_SPEED]
            r[tk.COURSE_RATE] = f[k.F_RATE]
            self.bank.has_track[t, i] = True

    def predicted(
        self, i: int, leader: int, lead: Floats, age: float, dx: float, dy: float
    ) -> tuple[float, float, float, float]:
        """Follower ``i``'s target from the leader's message, in ``i``'s odometry frame.

        Args:
            i: The follower.
            leader: The leader that sent the message.
            lead: The message's row (sent step, sender, heading, speed, turn
                rate, x, y).
            age: Steps since it was sent.
            dx: The target's place from the leader along the formation, m.
            dy: The same across it (to the left), m.

        Returns:
            ``(x, y, vx, vy)``: the target's position (m) and velocity (m/s).
        """
        f = self.feed[0, i]
        h, v, x, y = lead[2], lead[3], lead[5], lead[6]
        ahead = v * age * self.dt  # the leader moved on since it sent this
        theta, speed, lateral = f[k.F_HEADING], f[k.F_SPEED], f[k.F_LATERAL]
        c, s = math.cos(theta), math.sin(theta)
        ox = self._shape[leader, 0] - self._shape[i, 0] + x + ahead * math.cos(h)
        oy = self._shape[leader, 1] - self._shape[i, 1] + y + ahead * math.sin(h)
        return (
            ox + c * dx - s * dy,
            oy + s * dx + c * dy,
            speed * c - lateral * s,
            speed * s + lateral * c,
        )

    def send(self, observations: Mapping[str, np.ndarray]) -> None:
        """After the controller acted: the leader broadcasts, sets its speed; followers report."""
        g, env, state = self.gains, self.env, self.bank.state[self.team]
        for name, row in observations.items():
            i = self._index[name]
            if row[_IS_LEADER] > 0.5:
                h, v, w = float(state[i, tk.THETA]), float(row[_SPEED]), float(row[_TURN_RATE])
                if uses_feed(g):
                    x, y = float(state[i, tk.X]), float(state[i, tk.Y])
                    env.broadcast(name, LeaderState(h, v, w, x, y))
                if g.formation_feedback:
                    self._slow(env, i)
            elif g.formation_feedback and row[_HAS_TARGET] > 0.5:
                self.lags[i] = lag = self._lag(i, row)
                env.broadcast(name, LagReport(lag))
        self._step += 1

    def _lag(self, i: int, row: np.ndarray) -> float:
        """Follower ``i``'s distance from its slot (or how far behind it), m (0 without a track)."""
        if not self.bank.has_track[self.team, i]:
            return 0.0
        r = self.bank.state[self.team, i]
        theta = float(self.feed[0, i, k.F_HEADING] if self.feed[0, i, 0] > 0.5 else r[tk.COURSE])
        s_d, b_d = float(row[_SD]), float(row[_BD])
        c, s = math.cos(theta), math.sin(theta)
        cx, cy = -s_d * math.cos(b_d), -s_d * math.sin(b_d)
        ex = r[tk.PX] + c * cx - s * cy - r[tk.X]
        ey = r[tk.PY] + s * cx + c * cy - r[tk.Y]
        return c * ex + s * ey if self.gains.lag_along else math.hypot(ex, ey)

    def _slow(self, env: Any, leader: int) -> None:
        """The leader's speed fraction from its fresh lag reports, rate-limited, set in the env."""
        g = self.gains
        fresh = (self._step - self._lags[:, 0] <= self._fresh_steps) & (
            np.arange(len(self.agents)) != leader
        )
        worst = float(self._lags[fresh, 1].max()) if fresh.any() else 0.0
        excess = min(1.0, max(0.0, (worst - g.lag_tolerance) / g.lag_span))
        goal = 1.0 - (1.0 - g.min_leader_speed) * excess
        step = g.leader_rate * self.dt
        self.scale = min(1.0, max(0.0, self.scale + min(step, max(-step, goal - self.scale))))
        env.set_leader_speed(self.scale)
