"""Gymnasium registration of the single-agent wrappers (and their batched versions).

:func:`register_envs` runs when :mod:`formation_env` is imported, so that
``import formation_env`` followed by ``gymnasium.make("formation_env/...")``
works, and so does ``gymnasium.make("formation_env:formation_env/...")``
without the import. Entry points are strings: nothing heavy is imported until
an env is made.
"""

from __future__ import annotations

__all__ = ["ENV_IDS", "VECTOR_ENTRY_POINTS", "register_envs"]

ENV_IDS: dict[str, str] = {
    "formation_env/JointControl-v0": "formation_env.wrappers.joint:JointControlEnv",
    "formation_env/TargetReassignment-v0": (
        "formation_env.wrappers.target_reassignment:TargetReassignmentEnv"
    ),
}
"""Registered id -> entry point."""

VECTOR_ENTRY_POINTS: dict[str, str] = {
    "formation_env/JointControl-v0": "formation_env.vector.joint:JointControlVectorEnv",
}
"""Registered id -> vector entry point, for ``gymnasium.make_vec(id, num_envs=B,
vectorization_mode="vector_entry_point", ...)`` (one batched core, not ``B`` envs)."""


def register_envs() -> None:
    """Register every id of :data:`ENV_IDS` with Gymnasium (once; later calls do nothing)."""
    from gymnasium.envs.registration import register, registry

    for env_id, entry_point in ENV_IDS.items():
        if env_id not in registry:
            register(
                id=env_id,
                entry_point=entry_point,
                vector_entry_point=VECTOR_ENTRY_POINTS.get(env_id),
            )
