"""Formations of the thesis as preset scenarios, and generators of common formations.

The robots' types are those of the thesis tables
(:mod:`formation_env.robot_types`, whose :data:`ROBOT_TYPES` and
:func:`robot_type` this module re-exports); lengths are in mm and angles in
degrees. Formations use the scenario format's frame (README): x points in the
direction of movement, y to the left, and positions are rounded to 0.01 mm so
that they are short exact decimals.

Thesis angles are mirrored into that frame (see :mod:`formation_env.robot_types`).
Of the presets, the graph of only ``stairs-9-type4`` depends on the convention
(its staircase is not left-right symmetric: leader r4 mirrored, r3 as
printed); the other convention is the preset ``stairs-9-type4-printed``. The
symmetric formations use the mirrored sensor instead, the same graph.

The thesis prints no coordinates for the Section 5.3 formations (triangle of 7,
square of 8, stairs of 9), nor the side of the AIBO triangle; those presets are
reconstructions, and their descriptions say so. Section 5.3 formations use a
300 mm spacing, within the distance range of every type (type1 reaches 600 mm,
type3 675 mm). Type 2 sees only 41 degrees either side of straight ahead, so
in a formation of type2 robots every follower needs a robot ahead of it in that
cone; no square can give that (the robot second from the front sees the front
one at 45 degrees or more), so there is no ``square-8-type2`` preset; the
thesis draws no such team either.

Example:
    >>> preset("aibo-diamond").names
    ('Gavri', 'Ubu', 'Poli', 'Shayke')
    >>> [r.position for r in grid(2, spacing=300).robots]
    [(Decimal('0'), Decimal('150')), (Decimal('0'), Decimal('-150'))]
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
from collections.abc import Callable, Sequence
from decimal import Decimal

from formation_env.errors import ScenarioError
from formation_env.intervals import format_decimal, to_decimal
from formation_env.robot_types import ROBOT_TYPES, robot_type
from formation_env.scenario import Formation, Robot, Scenario

__all__ = [
    "FIXED_PRESETS",
    "GENERATORS",
    "ROBOT_TYPES",
    "column",
    "describe",
    "diamond",
    "grid",
    "line",
    "preset",
    "preset_names",
    "robot_type",
    "wedge",
]

Point = tuple[float, float]

_SPACING = 300.0
"""Neighbour spacing of the Section 5.3 reconstructions, in mm."""

_WEDGE_HALF_ANGLE = 32.0
"""Angle of each wedge arm from the rear axis (see :func:`wedge`)."""


def _mm(value: float) -> Decimal:
    """Round a coordinate to 0.01 mm, as an exact decimal such as ``651.04`` or ``150``."""
    return Decimal(round(value * 100)) / 100


def _scenario(
    name: str,
    types: Sequence[str],
    points: Sequence[Point],
    description: str,
    names: Sequence[str] | None = None,
) -> Scenario:
    """Build a scenario in mm with robot ``i`` of type ``types[i]`` at ``points[i]``."""
    names = names or [f"r{i}" for i in range(len(points))]
    robots = tuple(
        Robot(n, t, (_mm(x), _mm(y))) for n, t, (x, y) in zip(names, types, points, strict=True)
    )
    return Scenario(
        name=name,
        robot_types={t: robot_type(t) for t in sorted(set(types))},
        formation=Formation(robots),
        length_unit="mm",
        description=description,
    )


def _polar(distance: float, bearing: float) -> Point:
    angle = math.radians(bearing)
    return distance * math.cos(angle), distance * math.sin(angle)


def _line_points(count: int, spacing: float) -> list[Point]:
    return [(0.0, ((count - 1) / 2 - k) * spacing) for k in range(count)]


def _column_points(count: int, spacing: float) -> list[Point]:
    return [(-k * spacing, 0.0) for k in range(count)]


def _wedge_points(count: int, spacing: float) -> list[Point]:
    points = [(0.0, 0.0)]
    for k in range(1, count):
        x, y = _polar((k + 1) // 2 * spacing, 180 - _WEDGE_HALF_ANGLE)
        points.append((x, y if k % 2 else -y))
    return points


def _diamond_points(count: int, spacing: float) -> list[Point]:
    side = math.isqrt(count - 1) + 1
    cells = sorted(
        ((i, j) for i in range(side) for j in range(side)), key=lambda c: (c[0] + c[1], c[1] - c[0])
    )
    step = spacing / math.sqrt(2)
    return [(-(i + j) * step, (i - j) * step) for i, j in cells[:count]]


def _grid_points(count: int, spacing: float) -> list[Point]:
    columns = math.isqrt(count - 1) + 1
    return [
        (-(k // columns) * spacing, ((columns - 1) / 2 - k % columns) * spacing)
        for k in range(count)
    ]


_SHAPES: dict[str, tuple[Callable[[int, float], list[Point]], str]] = {
    "line": (_line_points, "abreast along y, r0 leftmost"),
    "column": (_column_points, "one behind the other, r0 in front"),
    "wedge": (_wedge_points, f"V, apex r0 in front, arms {_WEDGE_HALF_ANGLE:g} deg off the rear"),
    "diamond": (_diamond_points, "square lattice turned 45 deg, filled from the front apex"),
    "grid": (_grid_points, "rows of ceil(sqrt(count)), filled front to back, left to right"),
}


def _generate(kind: str, count: int, spacing: float, robot_type_name: str) -> Scenario:
    if isinstance(count, bool) or not isinstance(count, int) or count < 1:
        raise ScenarioError("count", f"must be an integer >= 1, got {count!r}")
    step = to_decimal(spacing, "spacing")
    if step <= 0:
        raise ScenarioError("spacing", f"must be positive, got {spacing!r}")
    body = robot_type(robot_type_name).radius
    if step < 2 * body:  # neighbours are ``spacing`` apart in every shape
        raise ScenarioError(
            "spacing",
            f"{spacing!r} mm is less than two {robot_type_name} radii ({2 * body} mm): "
            "neighbouring bodies would overlap",
        )
    points_of, shape = _SHAPES[kind]
    spacing_text = format_decimal(step)
    description = (
        f"Generated {kind}: {count} {robot_type_name} robots {spacing_text} mm apart, {shape}."
    )
    name = f"{kind}-{count}-{robot_type_name}"
    return _scenario(name, [robot_type_name] * count, points_of(count, float(step)), description)


def line(count: int, spacing: float = 350, robot_type: str = "type4") -> Scenario:
    """Robots abreast: side by side along y at x = 0, ``r0`` leftmost.

    Args:
        count: Number of robots, at least 1.
        spacing: Distance between neighbours in mm, positive.
        robot_type: One of :data:`ROBOT_TYPES`.

    Raises:
        ScenarioError: A bad argument; the field is the argument's name.
    """
    return _generate("line", count, spacing, robot_type)


def column(count: int, spacing: float = 350, robot_type: str = "type4") -> Scenario:
    """Robots one behind the other along -x, ``r0`` in front (arguments as :func:`line`)."""
    return _generate("column", count, spacing, robot_type)


def wedge(count: int, spacing: float = 350, robot_type: str = "type4") -> Scenario:
    """A V: apex ``r0`` in front, odd ids on the left arm and even ids on the right.

    Arms trail back at 32 degrees from the rear axis, ``spacing`` between
    neighbours on an arm: a follower sees the robot ahead on its arm at -32 (left
    arm) or +32 degrees, inside type2's 41-degree cone and clear of every preset
    type's range ends, which 30 degrees would hit (arguments as :func:`line`).
    """
    return _generate("wedge", count, spacing, robot_type)


def diamond(count: int, spacing: float = 350, robot_type: str = "type4") -> Scenario:
    """Points of a square lattice turned 45 degrees, filled row by row from the front apex.

    The lattice is ``n`` by ``n`` with ``n = ceil(sqrt(count))``; rows run back
    from the apex ``r0``, each left to right, so a square ``count`` gives a full
    diamond (arguments as :func:`line`).
    """
    return _generate("diamond", count, spacing, robot_type)


def grid(count: int, spacing: float = 350, robot_type: str = "type4") -> Scenario:
    """Rows of ``ceil(sqrt(count))`` robots centred on y = 0, filled front to back.

    Each row is filled left to right; the last row may be partial (arguments as :func:`line`).
    """
    return _generate("grid", count, spacing, robot_type)


GENERATORS: dict[str, Callable[..., Scenario]] = {
    f.__name__: f for f in (line, column, wedge, diamond, grid)
}
"""Formation generators by name; preset ``grid-100-type4`` is ``grid(100, robot_type="type4")``."""

_GENERATED = re.compile(rf"^({'|'.join(GENERATORS)})-(\d+)(?:-({'|'.join(ROBOT_TYPES)}))?$")

_EXAMPLES = ("line-5-type4", "column-5-type4", "wedge-7-type4", "diamond-9-type4", "grid-16-type4")


def _aibo_diamond() -> Scenario:
    points = [(651.04, -236.96), (393.92, 69.46), (257.12, -306.42), (0.0, 0.0)]
    return _scenario(
        "aibo-diamond",
        ["aibo"] * 4,
        points,
        "Thesis Table 5.1, Figure 5.1-b: AIBO diamond, rhombus of side 400 mm tilted 20 deg "
        "(the scenario format's reference coordinates); leader selected.",
        ["Gavri", "Ubu", "Poli", "Shayke"],
    )


def _aibo_triangle() -> Scenario:
    points = [_polar(350, -20), _polar(350, -80), (0.0, 0.0)]
    return _scenario(
        "aibo-triangle",
        ["aibo"] * 3,
        points,
        "Thesis Table 5.1, Section 5.1, Figure 5.1-a: AIBO triangle, Gavri 20 deg right of "
        "Shayke; equilateral side 350 mm is a reconstruction; leader selected.",
        ["Gavri", "Poli", "Shayke"],
    )


_SQUARE_8: list[Point] = [
    (-_SPACING * row, _SPACING * (1 - col))
    for row, col in ((0, 0), (0, 1), (0, 2), (1, 2), (2, 2), (2, 1), (2, 0), (1, 0))
]
"""Perimeter of a 3x3 square, 300 mm spacing: clockwise (seen from above) from the front left."""

_STAIRS_9: list[Point] = [(-_SPACING * ((k + 1) // 2), -200.0 * (k // 2)) for k in range(9)]
"""Staircase: alternately 300 mm back and 200 mm right, so each step's diagonal is 33.7 deg."""

_SECTION_53: dict[str, tuple[list[Point], str, dict[str, str]]] = {
    "triangle-7": (
        _wedge_points(7, _SPACING),
        f"wedge of 7, apex r0 in front, arms {_WEDGE_HALF_ANGLE:g} deg off the rear, 300 mm apart",
        {"type3": "5.16-a", "type4": "5.16-b"},
    ),
    "square-8": (
        _SQUARE_8,
        "perimeter of a 3x3 square, 300 mm spacing, r0 front left, ids clockwise",
        {"mixed": "5.17-c"},
    ),
    "stairs-9": (
        _STAIRS_9,
        "staircase of 9, steps 300 mm back then 200 mm right, r0 in front",
        {"type4": "5.18-a", "type1": "5.18-b", "type3": "5.18-c", "mixed": "5.18-d"},
    ),
}

_MIXED: dict[str, list[str]] = {
    "square-8": ["type1", "type2", "type1", "type3", "type2", "type1", "type2", "type2"],
    "stairs-9": ["type2", "type1", "type2", "type3", "type1", "type2", "type3", "type2", "type4"],
}

_DEFAULT_TEAM = {"triangle-7": "type3", "square-8": "type1", "stairs-9": "type4"}


def _section_53(name: str, shape: str, team: str) -> Scenario:
    points, geometry, figures = _SECTION_53[shape]
    types = _MIXED[shape] if team == "mixed" else [team] * len(points)
    figure = f", Figure {figures[team]}" if team in figures else ""
    description = f"Thesis Section 5.3{figure}: {team} team, {geometry} (reconstruction)."
    return _scenario(name, types, points, description)


def _fixed() -> dict[str, Callable[[], Scenario]]:
    fixed: dict[str, Callable[[], Scenario]] = {
        "aibo-diamond": _aibo_diamond,
        "aibo-triangle": _aibo_triangle,
    }
    for shape in _SECTION_53:
        teams = ["type1", "type2", "type3", "type4", *(["mixed"] if shape in _MIXED else [])]
        for team in teams:
            if (shape, team) == ("square-8", "type2"):
                continue  # no legal control graph exists (see the module docstring)
            name = f"{shape}-{team}"
            fixed[name] = functools.partial(_section_53, name, shape, team)
        fixed[shape] = functools.partial(_section_53, shape, shape, _DEFAULT_TEAM[shape])
    # The one team whose control graph depends on the angle convention (module docstring)
    fixed["stairs-9-type4-printed"] = functools.partial(
        _section_53, "stairs-9-type4-printed", "stairs-9", "type4-printed"
    )
    return fixed


_FIXED = _fixed()

FIXED_PRESETS: tuple[str, ...] = tuple(_FIXED)
"""Names of the thesis presets (every preset but the generated ones)."""


def preset_names() -> list[str]:
    """Names of the fixed presets, then example names of generated formations.

    A generated name is ``KIND-COUNT`` or ``KIND-COUNT-TYPE`` with ``KIND`` one of
    :data:`GENERATORS`, e.g. ``grid-100-type4`` or ``grid-100`` (type4, 350 mm).
    """
    return [*_FIXED, *_EXAMPLES]


def preset(name: str) -> Scenario:
    """Return the preset scenario called ``name`` (see :func:`preset_names`).

    Raises:
        ScenarioError: ``name`` is not a preset (field ``preset``), or a
            generated name has a bad count (field ``count``).
    """
    if not isinstance(name, str):
        raise ScenarioError("preset", f"expected a preset name, got {name!r}")
    if name in _FIXED:
        return _FIXED[name]()
    match = _GENERATED.match(name)
    if match is None:
        raise ScenarioError(
            "preset",
            f"unknown preset {name!r}; presets are {', '.join(_FIXED)}, "
            f"or KIND-COUNT[-TYPE] with KIND in {list(GENERATORS)} (e.g. {', '.join(_EXAMPLES)})",
        )
    kind, count, type_name = match.groups()
    scenario = GENERATORS[kind](int(count), robot_type=type_name or "type4")
    return dataclasses.replace(scenario, name=name)


def describe(name: str) -> str:
    """One-line description of preset ``name``, for ``formation-env presets``.

    Raises:
        ScenarioError: ``name`` is not a preset (field ``preset``).
    """
    return preset(name).description
