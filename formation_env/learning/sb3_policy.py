"""A trained stable-baselines3 model as a learned reassignment policy: loading and choosing.

:func:`load_sb3` reads a model directory's ``model.zip`` (``MaskablePPO`` or
``PPO``) on the CPU and wraps it as :class:`SB3Policy`, which picks the most
likely *legal* slot of a decision, so neither algorithm ever picks a masked
one. Separate from training (:mod:`formation_env.learning.sb3`): what runs a
trained model needs none of the training's options, callbacks or files.

Torch and stable-baselines3 are imported when first used.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from formation_env.errors import ScenarioError
from formation_env.learning import TrainConfig

if TYPE_CHECKING:
    from stable_baselines3.common.base_class import BaseAlgorithm

__all__ = ["SB3Policy", "algorithm_class", "load_sb3"]


def algorithm_class(algo: str) -> type[BaseAlgorithm]:
    """The SB3 class of ``algo``; a missing ``rl`` extra is a ScenarioError."""
    try:
        if algo == "maskable-ppo":
            from sb3_contrib import MaskablePPO

            return MaskablePPO
        if algo == "ppo":
            from stable_baselines3 import PPO

            return PPO
    except ImportError as error:
        raise ScenarioError(
            "algo", f"{algo} needs the rl extra (pip install 'formation-env[rl]'): {error}"
        ) from None
    raise ScenarioError("algo", f"expected maskable-ppo or ppo, got {algo!r}")


@dataclasses.dataclass
class SB3Policy:
    """A trained SB3 model as a :class:`~formation_env.learning.LearnedPolicy`.

    Attributes:
        config: What it was trained on.
        model: The ``MaskablePPO`` or ``PPO`` model (on the CPU).
    """

    config: TrainConfig
    model: BaseAlgorithm = dataclasses.field(repr=False)

    def choose(self, observation: npt.NDArray[np.float32], mask: npt.NDArray[np.bool_]) -> int:
        """The most likely slot among the legal ones (``mask``).

        Raises:
            ScenarioError: An observation or mask of the wrong shape (another scenario?).
        """
        import torch

        obs = np.asarray(observation, dtype=np.float32)
        legal = np.asarray(mask, dtype=bool)
        shape = self.model.observation_space.shape
        if obs.shape != shape:
            raise ScenarioError("observation", f"expected shape {shape}, got {obs.shape}")
        n = int(getattr(self.model.action_space, "n", 0))
        if legal.shape != (n,) or not legal.any():
            raise ScenarioError(
                "mask", f"expected {n} booleans, some true, got shape {legal.shape}"
            )
        if self.config.algo == "maskable-ppo":
            predict: Any = self.model.predict
            action, _ = predict(obs, action_masks=legal, deterministic=True)
            return int(action)
        policy: Any = self.model.policy
        tensor, _ = policy.obs_to_tensor(obs)
        with torch.no_grad():
            probs = policy.get_distribution(tensor).distribution.probs
        p = probs.reshape(-1).cpu().numpy()
        return int(np.argmax(np.where(legal, p, -1.0)))


def load_sb3(folder: Path, config: TrainConfig) -> SB3Policy:
    """Load ``folder/model.zip`` (``MaskablePPO`` or ``PPO`` after ``config.algo``) on the CPU.

    Raises:
        ScenarioError: No model file, or one that does not load (field ``model``).
    """
    file = Path(folder) / "model.zip"
    if not file.is_file():
        raise ScenarioError("model", f"{folder} has no model.zip")
    cls = algorithm_class(config.algo)
    try:
        model = cls.load(file, device="cpu")
    except Exception as error:
        raise ScenarioError("model", f"{file}: {error}") from None
    model.policy.set_training_mode(False)
    return SB3Policy(config, model)
