"""Named detection-noise models, shared by the evaluation and the learned-reassignment wrappers."""

from __future__ import annotations

from formation_env.errors import ScenarioError
from formation_env.world.config import DetectionModel

__all__ = ["NOISE_MODELS", "noise_model"]

NOISE_MODELS: dict[str, DetectionModel | None] = {
    "default": None,
    "blob-bursts": DetectionModel(
        base_probability=1.0, knee=0.6, falloff=0.3, miss_correlation=0.95
    ),
}
"""Detection models by name (``None``: the env's default).

``blob-bursts`` is the noise of the thesis's AIBOs as Section 5.1 describes
it: colour-blob detection that is reliable up to 600 mm and fades beyond it
(every marker equally visible), with misses that come in bursts (each frame's
miss makes the next one likelier, ``miss_correlation`` 0.95). In the AIBO
diamond only Shayke's view of the leader (692.8 mm) is past the knee: it
detects the leader in 73% of frames, in runs of misses 2.7 s long on
average, and loses it often; every other edge of the diamond and the
triangle is below 600 mm and never misses by noise (it can still lose its
target by geometry: out of view, range or sight)."""


def noise_model(name: str) -> DetectionModel | None:
    """The detection model called ``name`` (``None``: the env's default).

    Raises:
        ScenarioError: No such model (field ``noise``).
    """
    if name not in NOISE_MODELS:
        raise ScenarioError("noise", f"must be one of {', '.join(NOISE_MODELS)}, got {name!r}")
    return NOISE_MODELS[name]
