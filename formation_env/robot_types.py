"""The robot types of the thesis's tables, as :class:`~formation_env.scenario.RobotType` values.

``type1`` (Table 3.1), ``type2``-``type4`` (Tables 5.6-5.8) and ``aibo``
(Table 5.1); lengths are in mm and angles in degrees. The tables are data
transcribed from the thesis, kept apart from the formations that place robots
of these types and the lookup of presets by name
(:mod:`formation_env.presets`, which re-exports :data:`ROBOT_TYPES` and
:func:`robot_type`).

One angle convention holds for every thesis table: the thesis's positive
angles are to the right (Section 5.1 puts Gavri "20 degrees to the right of
Shayke", and the diamond's coordinates put Gavri at negative y), the scenario
format's to the left, so every thesis angle is mirrored: ``[a, b]`` becomes
``[-b, -a]``. Every table but one is symmetric, so mirroring leaves it
unchanged: Table 5.8's type-4 pans (``type4``) are the exception, and so are
the pan tables written for Section 5.1
(:mod:`formation_env.evaluation.variants`). The type-4 pans as printed are the
robot type ``type4-printed``.

Example:
    >>> robot_type("aibo").sensors[0].name
    'head'
    >>> "type4-printed" in ROBOT_TYPES
    True
"""

from __future__ import annotations

from decimal import Decimal

from formation_env.errors import ScenarioError
from formation_env.intervals import Interval
from formation_env.scenario import ATTRIBUTES, CostEntry, RobotType, Sensor, SensorTable

__all__ = ["ROBOT_TYPES", "robot_type"]

_BODY_RADIUS = Decimal(100)
"""Body radius of type1-type4 in mm: our choice, the thesis gives none."""


def _table(attribute: str, rows: str) -> SensorTable:
    """Build a table from rows written as in the thesis: ``"[0, 450] 0.4 | (450, 600] 0.75"``."""
    entries = []
    for row in rows.split("|"):
        interval, cost = row.strip().rsplit(" ", 1)
        entries.append(CostEntry(Interval.parse(interval, attribute), Decimal(cost)))
    return SensorTable(attribute, tuple(entries))


def _sensor(name: str, distance: str, field_of_view: str, pan: str) -> Sensor:
    d, f, p = (
        _table(a, rows) for a, rows in zip(ATTRIBUTES, (distance, field_of_view, pan), strict=True)
    )
    return Sensor(name, d, f, p)


_TYPE4_PANS_PRINTED = (
    "[0, 10] | [-180, -170] | [-82, -72] | [-36, -26] | [36, 46] | [72, 82] | "
    "[108, 118] | [114, 124]"
)
"""Pans of sensors s1-s8 of type4 (Table 5.8), as printed (the thesis's frame): the last two
overlap."""

_TYPE4_PANS = (
    "[-10, 0] | [170, 180] | [72, 82] | [26, 36] | [-46, -36] | [-82, -72] | "
    "[-118, -108] | [-124, -114]"
)
"""Table 5.8's pans in the scenario format's frame: every angle mirrored (see the module
docstring); the printed [-180, -170] becomes [170, 180], as -180 is not an angle here."""


def _type4(pans: str) -> RobotType:
    return RobotType(
        tuple(
            _sensor(f"s{k}", "[0, 400] 0.1 | (400, 900] 0.2", "[-20, 20] 0.3", f"{pan} 0.1")
            for k, pan in enumerate(pans.split(" | "), start=1)
        ),
        _BODY_RADIUS,
    )


_ROBOT_TYPES: dict[str, RobotType] = {
    "type1": RobotType(
        (
            _sensor(
                "s1",
                "[0, 450] 0.4 | (450, 600] 0.75",
                "[-30, 30] 0.2 | (30, 50] 0.4 | [-50, -30) 0.4",
                "[-90, 90] 0.6",
            ),
        ),
        _BODY_RADIUS,
    ),
    "type2": RobotType(
        (_sensor("s1", "[0, 100] 0 | (100, 800] 0.1", "[-36, 36] 0.1", "[-5, 5] 0.1"),),
        _BODY_RADIUS,
    ),
    "type3": RobotType(
        (
            _sensor(
                "s1",
                "[0, 310] 0.4 | (310, 675] 0.7",
                "[-30, 30] 0.2",
                "[-90, -5) 0.6 | [-5, 5] 0.4 | (5, 90] 0.6",
            ),
        ),
        _BODY_RADIUS,
    ),
    "type4": _type4(_TYPE4_PANS),
    "type4-printed": _type4(_TYPE4_PANS_PRINTED),
    "aibo": RobotType(
        (
            _sensor(
                "head",
                "[200, 1500] 0.4",
                "[-35, 35] 0.5",
                "[-90, -40) 0.7 | [-40, 40] 0.2 | (40, 90] 0.7",
            ),
        ),
        Decimal(150),
    ),
}

ROBOT_TYPES: tuple[str, ...] = tuple(_ROBOT_TYPES)
"""Names of the preset robot types."""


def robot_type(name: str) -> RobotType:
    """Return a preset robot type.

    ``type1`` (Table 3.1), ``type2`` (Table 5.6), ``type3`` (Table 5.7) and
    ``type4`` (Table 5.8) have a body radius of 100 mm, our choice; ``aibo``
    (Table 5.1, one sensor ``head``) has 150 mm. ``type4`` has sensors ``s1``-``s8``
    with the distance and field-of-view rows of sensor 1 and the pans of Table 5.8
    in printed order; the last, ``[114, 124]``, overlaps ``[108, 118]`` as printed.

    Args:
        name: One of :data:`ROBOT_TYPES`.

    Raises:
        ScenarioError: ``name`` is not a preset robot type (field ``robot_type``).
    """
    if name not in _ROBOT_TYPES:
        raise ScenarioError(
            "robot_type", f"unknown robot type {name!r}; known types are {list(ROBOT_TYPES)}"
        )
    return _ROBOT_TYPES[name]
