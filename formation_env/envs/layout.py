"""Observation and state layouts of ``formation_v0``: one table, used everywhere.

Each entry names an index of the per-agent observation vector, its bounds and
its unit, so that the space, the docstring table and the code that fills the
vector cannot drift apart.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

if TYPE_CHECKING:
    from gymnasium import spaces

__all__ = [
    "OBSERVATION",
    "OBSERVATION_SIZE",
    "PROXIMITY_RANGE",
    "STATE_PER_ROBOT",
    "Field",
    "obs_index",
    "observation_space",
    "state_space",
    "table",
]


class Field(NamedTuple):
    """One index of the observation vector."""

    name: str
    low: float
    high: float
    unit: str
    meaning: str


_PI = math.pi
_FAR = 1000.0  # m: beyond any sensor range or arena
_FAST = 100.0  # m/s or rad/s: beyond any robot's limits
_MANY = 1e9  # steps or messages

PROXIMITY_RANGE = 0.3
"""Range of the proximity ring, m: gaps to obstacles and robots are seen up to this far.

A ring of short-range distance sensors (infrared or sonar, as on most small
robots) around the body. Its readings (``obstacle_gap``, ``robot_gap``) are
gaps between surfaces, so 0 means touching; nothing within range reads as
the range itself with bearing 0.
"""

OBSERVATION: tuple[Field, ...] = (
    Field("detected", 0, 1, "-", "1 when the target was detected this step"),
    Field("separation", 0, _FAR, "m", "measured distance to the target (0 when not detected)"),
    Field(
        "bearing",
        -_PI,
        _PI,
        "rad",
        "measured bearing of the target from the heading (0 when not detected)",
    ),
    Field("desired_separation", 0, _FAR, "m", "separation of the current edge in the formation"),
    Field("desired_bearing", -_PI, _PI, "rad", "bearing of the current edge in the formation"),
    Field("pan", -2 * _PI, 2 * _PI, "rad", "pan of the active sensor from the heading"),
    Field("frames_lost", 0, _MANY, "steps", "steps since the target was last detected"),
    Field("speed", -_FAST, _FAST, "m/s", "own forward speed"),
    Field("turn_rate", -_FAST, _FAST, "rad/s", "own turn rate"),
    Field("inbox", 0, _MANY, "messages", "messages waiting in the robot's inbox"),
    Field("has_target", 0, 1, "-", "1 for a follower with a target, 0 for the leader"),
    Field("is_leader", 0, 1, "-", "1 for the leader"),
    Field("last_separation", 0, _FAR, "m", "last measured separation (held while lost)"),
    Field("last_bearing", -_PI, _PI, "rad", "last measured bearing (held while lost)"),
    Field("pan_min", -2 * _PI, 2 * _PI, "rad", "lower pan limit of the active sensor"),
    Field("pan_max", -2 * _PI, 2 * _PI, "rad", "upper pan limit of the active sensor"),
    Field(
        "fov_min", -2 * _PI, 2 * _PI, "rad", "lower edge of the field of view from the sensor axis"
    ),
    Field(
        "fov_max", -2 * _PI, 2 * _PI, "rad", "upper edge of the field of view from the sensor axis"
    ),
    Field(
        "obstacle_gap",
        0,
        PROXIMITY_RANGE,
        "m",
        "gap from the body to the nearest obstacle or arena wall (the proximity range when none)",
    ),
    Field("obstacle_bearing", -_PI, _PI, "rad", "bearing of that nearest point from the heading"),
    Field(
        "robot_gap",
        0,
        PROXIMITY_RANGE,
        "m",
        "gap from the body to the nearest other robot's body (the proximity range when none)",
    ),
    Field("robot_bearing", -_PI, _PI, "rad", "bearing of that robot's centre from the heading"),
)

STATE_PER_ROBOT: tuple[str, ...] = (
    "x (m)",
    "y (m)",
    "cos heading",
    "sin heading",
    "speed (m/s)",
    "turn rate (rad/s)",
    "pan (rad)",
    "detected",
    "frames lost",
    "target id (-1: none)",
)
"""Per-robot block of ``state()``, robots in id order; the leader's id follows the blocks."""

OBSERVATION_SIZE = len(OBSERVATION)
"""Length of one agent's observation vector (22)."""

_INDEX = {f.name: i for i, f in enumerate(OBSERVATION)}


def obs_index(name: str) -> int:
    """Index of the observation field ``name``."""
    return _INDEX[name]


def observation_space() -> spaces.Box:
    """The per-agent observation space (float32)."""
    from gymnasium import spaces

    low = np.array([f.low for f in OBSERVATION], dtype=np.float32)
    high = np.array([f.high for f in OBSERVATION], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def state_space(n: int) -> spaces.Box:
    """The global state's space for ``n`` robots: ``10 n + 1`` float32 values.

    Per robot the block of :data:`STATE_PER_ROBOT`, then the leader's id;
    bounds as the observation's (positions within ``+-1000`` m, ids from -1).
    """
    from gymnasium import spaces

    block_low = [-_FAR, -_FAR, -1.0, -1.0, -_FAST, -_FAST, -2 * _PI, 0.0, 0.0, -1.0]
    block_high = [_FAR, _FAR, 1.0, 1.0, _FAST, _FAST, 2 * _PI, 1.0, _MANY, n - 1.0]
    low = np.array([*(block_low * n), 0.0], dtype=np.float32)
    high = np.array([*(block_high * n), n - 1.0], dtype=np.float32)
    return spaces.Box(low, high, dtype=np.float32)


def table() -> str:
    """The observation layout as a Markdown table (for docs and the env docstring)."""
    rows = ["| index | name | unit | meaning |", "|---|---|---|---|"]
    rows += [f"| {i} | {f.name} | {f.unit} | {f.meaning} |" for i, f in enumerate(OBSERVATION)]
    return "\n".join(rows)
