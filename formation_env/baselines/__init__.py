"""Scripted baselines: the thesis's controller and switching protocol.

* :func:`make_policy` (:mod:`~formation_env.baselines.policy`): the scripted
  policy by name, ``fixed``, ``static``, ``dynamic``, ``dynamic-ack`` or
  ``centralized``, with ``policy.act(observations) -> actions``.
* :mod:`~formation_env.baselines.controller`: separation-bearing control of
  each follower from its own readings (Desai et al.'s l-psi law, a
  virtual-target-point law) and pan control.
* :mod:`~formation_env.baselines.protocol`: the distributed switching protocol
  (thesis Algorithm 7 with Algorithms 8 and 9), one instance per robot.
* :mod:`~formation_env.baselines.episode`: one episode and its metrics.
"""

from __future__ import annotations

from formation_env.baselines.controller import ControllerGains, FormationController
from formation_env.baselines.episode import LEADER_KEYS, METRIC_KEYS, EpisodeResult, run_episode
from formation_env.baselines.policy import POLICIES, ScriptedPolicy, make_policy
from formation_env.baselines.protocol import ProtocolConfig, ProtocolStats, SwitchingProtocol
from formation_env.baselines.run import run_scripted

__all__ = [
    "LEADER_KEYS",
    "METRIC_KEYS",
    "POLICIES",
    "ControllerGains",
    "EpisodeResult",
    "FormationController",
    "ProtocolConfig",
    "ProtocolStats",
    "ScriptedPolicy",
    "SwitchingProtocol",
    "make_policy",
    "run_episode",
    "run_scripted",
]
