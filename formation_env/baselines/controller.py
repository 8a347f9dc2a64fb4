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

**Formation aids** (off by default). With the switches of
:mod:`~formation_env.baselines.aids` the course is the leader's broadcast
heading, turn rate and the rigid formation's speed instead of the tracker's
(feed-forward), and the off-axle point's goal turns with the robot's heading
in a rigid turn (turn-aware slot); the laws are otherwise the same.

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
A robot whose type cannot reverse (``reverse: false``) has 0 as its reverse
limit whatever ``max_reverse`` says: where a law asks it for a backward speed,
``v_j`` is 0 and it keeps only the turn (clipped to ``max_turn``), so with its
target or slot behind it stands and turns instead of backing up (the align
law and the obstacle barrier clip ``v_j`` at 0 likewise).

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

**Implementation.** :class:`FormationController` is a view of one team of a
:class:`~formation_env.baselines.batch_controller.BatchFormationController`
(``B = 1``), whose numba kernels (:mod:`~formation_env.baselines.kernels`) run
the laws above for many teams at once; both give bit-identical actions.
"""

from __future__ import annotations

from collections.abc import Collection, Mapping
from typing import Any

import numpy as np

from formation_env.baselines.batch_controller import BatchFormationController
from formation_env.baselines.estimator import TargetTracker
from formation_env.baselines.gains import LAWS, ControllerGains

__all__ = ["LAWS", "ControllerGains", "FormationController"]


class FormationController:
    """Scripted separation-bearing control of every follower of ``env`` (see module docstring).

    Args:
        env: A ``formation_v0`` parallel env; only its agent names, ``options.dt``,
            ``options.dynamics`` and ``options.can_reverse`` are read, never
            its true state.
        gains: The gains (default :class:`ControllerGains`).
        **overrides: Fields of ``gains`` to replace, e.g. ``law="vtp"``.

    Raises:
        ScenarioError: A bad gain or an unknown field, named in the message.

    Attributes:
        gains: The gains in use.
        agents: The robots' names (the env's ``possible_agents``).
        dt: Control step, s.
        batch: The one-team :class:`BatchFormationController` doing the work.
        trackers: Per agent, a live view of its target tracker.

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
        self.batch = BatchFormationController.from_env(env, 1, gains, **overrides)
        self.gains: ControllerGains = self.batch.gains
        self.agents: list[str] = list(self.batch.agents)
        self.dt = self.batch.dt
        self._index = {a: i for i, a in enumerate(self.agents)}
        self.trackers: dict[str, TargetTracker] = {
            a: TargetTracker.view(self.batch.bank, 0, i) for a, i in self._index.items()
        }
        size = self.batch.observation_size
        self._obs = np.zeros((1, len(self.agents), size), dtype=np.float64)

    def reset(self) -> None:
        """Forget every estimate and odometry: call at the start of each episode."""
        self.batch.reset()

    def act(
        self,
        observations: Mapping[str, np.ndarray],
        halted: Collection[str] = (),
        feed: np.ndarray | None = None,
    ) -> dict[str, np.ndarray]:
        """Actions for every agent in ``observations``; call once per env step.

        Agents missing from ``observations`` keep their estimates as they are.

        Args:
            observations: Each agent's observation vector (as the env returns them).
            halted: Robots told to stop and wait: they stand still but keep panning.
            feed: ``(1, N, 6)`` courses replacing the trackers' (see
                :meth:`BatchFormationController.act`); ``None``: the trackers'.

        Returns:
            Per agent a float32 ``(3,)`` action in [-1, 1]: forward, turn, pan rate.
        """
        n = len(self.agents)
        obs = self._obs
        active = np.zeros((1, n), dtype=np.bool_)
        halt = np.zeros((1, n), dtype=np.bool_)
        rows = []
        for agent, o in observations.items():
            i = self._index[agent]
            obs[0, i] = o
            active[0, i] = True
            halt[0, i] = agent in halted
            rows.append((agent, i))
        out = self.batch.act(obs, halt, active, feed)
        return {agent: out[0, i] for agent, i in rows}
