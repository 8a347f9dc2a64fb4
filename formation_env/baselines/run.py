"""One scripted episode from plain settings: what ``formation-env run`` does."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from formation_env.arguments import check_seed
from formation_env.baselines.episode import EpisodeResult, run_episode
from formation_env.baselines.policy import make_policy
from formation_env.errors import ScenarioError
from formation_env.files import check_output
from formation_env.world.config import ChannelConfig, Fault
from formation_env.world.noise import noise_model

__all__ = ["check_video", "run_scripted"]


def check_video(video: str | Path) -> Path:
    """Check a video path before the episode runs: ``.mp4`` or ``.gif``, writable.

    Raises:
        ScenarioError: Another suffix, or a path that cannot be written (field ``video``).
    """
    path = Path(video)
    if path.suffix.lower() not in (".mp4", ".gif"):
        raise ScenarioError("video", f"expected a .mp4 or .gif file, got {str(video)!r}")
    return check_output(path, "video", directory=False)


def run_scripted(
    policy: str = "dynamic",
    scenario: Any = "aibo-diamond",
    course: Any = None,
    *,
    faults: Sequence[Fault | str] = (),
    message_loss: float = 0.0,
    latency: int = 1,
    seed: int | None = 0,
    noise: str = "default",
    big_loss: int | None = None,
    max_cycles: int = 1500,
    video: str | Path | None = None,
    policy_params: dict[str, Any] | None = None,
    video_every: int = 1,
    video_fps: int | None = None,
    **env_options: Any,
) -> EpisodeResult:
    """Run one episode of the scripted ``policy`` and score it.

    Args:
        policy: A name of :data:`~formation_env.baselines.policy.POLICIES`.
        scenario: A preset name, a scenario file or a Scenario.
        course: A course name or Course (``None``: the scenario's, else ``straight-6m``).
        faults: Scheduled faults, as :class:`Fault` or in the syntax of
            :meth:`Fault.from_spec` (``"stuck-pan:Shayke:60"``).
        message_loss: Probability that one receiver misses one message.
        latency: Steps a message takes.
        seed: Seed of the episode (a whole number >= 0, or ``None``: fresh entropy).
        noise: A detection-noise name of :data:`~formation_env.world.noise.NOISE_MODELS`.
        big_loss: Consecutive lost frames that start the switching protocol
            (``None``: the env's default, 11).
        max_cycles: Steps before the episode is truncated.
        video: Write a video of the episode here (``.mp4`` or ``.gif``; missing
            directories are created).
        policy_params: Controller gains and protocol settings by name.
        video_every: Keep one frame in this many steps in the video (and the last).
        video_fps: Frames per second of the video (default: the env's, 10).
        **env_options: Further options of ``formation_v0``.

    Raises:
        ScenarioError: A bad setting, named.
    """
    from formation_env.envs import parallel_env

    if seed is not None:
        check_seed(seed)
    if video is not None:
        check_video(video)
    options = dict(env_options)
    detection = noise_model(noise)
    if detection is not None:
        options.setdefault("detection", detection)
    if big_loss is not None:
        options["big_loss"] = big_loss
    env = parallel_env(
        scenario,
        course,
        render_mode="rgb_array" if video is not None else None,
        max_cycles=max_cycles,
        faults=tuple(f if isinstance(f, Fault) else Fault.from_spec(f) for f in faults),
        channel=ChannelConfig(latency=latency, loss=message_loss),
        **options,
    )
    try:
        scripted = make_policy(policy, env, **(policy_params or {}))
        return run_episode(env, scripted, seed=seed, video=video, fps=video_fps, every=video_every)
    finally:
        env.close()
