"""Single-agent (Gymnasium) views of ``formation_v0``.

Each is registered with Gymnasium when :mod:`formation_env` is imported (see
:mod:`formation_env.registration`):

======================================  ==========================================
id                                      class
======================================  ==========================================
``formation_env/JointControl-v0``       :class:`JointControlEnv`: one flat action
                                        drives every robot (centralised control)
======================================  ==========================================
"""

from __future__ import annotations

from formation_env.wrappers.joint import JointControlEnv

__all__ = ["JointControlEnv"]
