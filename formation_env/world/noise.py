"""Named detection-noise models, and the pre-registered family the evaluation sweeps.

The thesis's robots lost their targets through colour-blob detection. The
thesis describes this only in words (Section 5.1: "the detection of color
blobs becomes unreliable with distance", so Shayke lost the leader, 692.8 mm
away, "intermittently"; the camera's "effective view-field" is [-35, 35] deg of
about 120; pans kept within [-40, 40] deg "tend to produce better results";
Section 6: "the quality of detecting blob depends on its color"). No single
detection model is implied by those words, so no verdict should rest on one.

:data:`NOISE_FAMILY` names five models. They were fixed in code before any
evaluation ran under them. Each model takes one of the thesis's statements
as the cause of the losses; the parameters that statement leaves open come
from the AIBO ERS-7 figures the thesis gives (Table 5.1, Section 5.1).
``formation-env evaluate --sweep noise`` runs an experiment under each model,
and every verdict then reports its ``robustness``: the share of the models
under which it agrees.

The default, :data:`DEFAULT_NOISE` (``blob-bursts``), is picked by a rule,
not by which model agrees most: it is the model whose fading edge, between
the diamond's 400 mm and 692.8 mm edges, is the only one the thesis itself
reports. It was also the evaluation's noise model before the family existed.

=====================  =========================================================
model                  what causes the losses, and where its numbers come from
=====================  =========================================================
``blob-bursts``        Distance. Detection is sure up to 0.6 m and fades by e
                       every 0.3 m beyond. 0.6 m is the round number between
                       the diamond's 400 mm edges, which the thesis reports as
                       reliable, and Shayke's 692.8 mm edge, which it reports
                       as not. Misses come in bursts (correlation 0.95), since
                       a lost blob stays lost for a while.
``blob-near``          The same fade, starting at 0.3 m: every edge of the
                       diamond misses, the long one most. This tests whether
                       the findings need the fade to start exactly between the
                       two edge lengths.
``blob-independent``   ``blob-bursts`` with independent misses (correlation 0),
                       so losses are short and frequent instead of long.
``view-edge``          Where the target is in the image. Detection does not fade
                       with distance over the AIBO's 1.5 m range; it falls to 0
                       over the outer 10 deg of the ±35 deg effective field,
                       half the angle an AIBO body (about 180 mm wide)
                       subtends at 0.5 m, where its blob leaves the image.
                       Misses come in bursts, as in ``blob-bursts``.
``pan-limited``        The pan. Beyond the ±40 deg pan that the thesis found
                       to work better, detection is halved; it does not fade
                       with distance. Misses come in bursts.
=====================  =========================================================

Per-colour visibility (Section 6) is not in the family: the thesis names no
colour and no rate, so any choice would be a guess fitted after the fact.
``DetectionModel.marker_visibility`` is there for a user who has measured it.
"""

from __future__ import annotations

import dataclasses
import math

from formation_env.errors import ScenarioError
from formation_env.world.config import DetectionModel

__all__ = ["DEFAULT_NOISE", "NOISE_FAMILY", "NOISE_MODELS", "noise_model"]

_BLOB = DetectionModel(base_probability=1.0, knee=0.6, falloff=0.3, miss_correlation=0.95)
_NO_FADE = 1.5
"""The AIBO's longest measured distance, m (Table 5.1): no fade within reach."""

NOISE_MODELS: dict[str, DetectionModel | None] = {
    "default": None,
    "blob-bursts": _BLOB,
    "blob-near": dataclasses.replace(_BLOB, knee=0.3),
    "blob-independent": dataclasses.replace(_BLOB, miss_correlation=0.0),
    "view-edge": DetectionModel(
        base_probability=1.0, knee=_NO_FADE, miss_correlation=0.95, edge_width=math.radians(10)
    ),
    "pan-limited": DetectionModel(
        base_probability=1.0,
        knee=_NO_FADE,
        miss_correlation=0.95,
        pan_limit=math.radians(40),
        pan_factor=0.5,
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
target by geometry: out of view, range or sight). The module docstring
describes the others."""

NOISE_FAMILY: tuple[str, ...] = (
    "blob-bursts",
    "blob-near",
    "blob-independent",
    "view-edge",
    "pan-limited",
)
"""The pre-registered family of ``--sweep noise``, the default first."""

DEFAULT_NOISE = NOISE_FAMILY[0]
"""The evaluation's noise model (chosen by the rule in the module docstring)."""


def noise_model(name: str) -> DetectionModel | None:
    """The detection model called ``name`` (``None``: the env's default).

    Raises:
        ScenarioError: No such model (field ``noise``).
    """
    if name not in NOISE_MODELS:
        raise ScenarioError("noise", f"must be one of {', '.join(NOISE_MODELS)}, got {name!r}")
    return NOISE_MODELS[name]
