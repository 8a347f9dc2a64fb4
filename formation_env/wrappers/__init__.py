"""Single-agent (Gymnasium) views of ``formation_v0``.

Each is registered with Gymnasium when :mod:`formation_env` is imported (see
:mod:`formation_env.registration`):

======================================  ==========================================
id                                      class
======================================  ==========================================
``formation_env/JointControl-v0``       :class:`JointControlEnv`: one flat action
                                        drives every robot (centralised control)
``formation_env/TargetReassignment-v0`` :class:`TargetReassignmentEnv`: choose the
                                        new target of a robot that lost its own
======================================  ==========================================

:class:`ParallelTargetReassignmentEnv` is the decentralised PettingZoo variant
(each robot chooses its own target); :mod:`~formation_env.wrappers.reassignment`
holds the decision process both share, :mod:`~formation_env.wrappers.decisions`
its per-team choice code, and :mod:`~formation_env.wrappers.batch_reassignment`
the same process for a batch of teams (what training at scale steps).
"""

from __future__ import annotations

from formation_env.wrappers.joint import JointControlEnv
from formation_env.wrappers.target_reassignment import (
    ParallelTargetReassignmentEnv,
    TargetReassignmentEnv,
)

__all__ = ["JointControlEnv", "ParallelTargetReassignmentEnv", "TargetReassignmentEnv"]
