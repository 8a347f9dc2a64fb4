"""Hypothesis strategies for small random scenarios, shared by the graph tests."""

from __future__ import annotations

import dataclasses
from decimal import Decimal

from hypothesis import strategies as st

from formation_env.scenario import AttributeWeights, Formation, Robot, RobotType, Scenario, Sensor

COSTS = ["0", "0.1", "0.2", "0.3", "0.5", "1", "inf"]


def _entry(draw: st.DrawFn, lo_pool: list[int], width_pool: list[int]) -> tuple[str, str]:
    lo = draw(st.sampled_from(lo_pool))
    hi = lo + draw(st.sampled_from(width_pool))
    opening = draw(st.sampled_from("[("))
    closing = draw(st.sampled_from("])"))
    if lo == hi:
        opening, closing = "[", "]"
    return f"{opening}{lo}, {hi}{closing}", draw(st.sampled_from(COSTS))


@st.composite
def sensors(draw: st.DrawFn, name: str) -> Sensor:
    def table(lo_pool: list[int], width_pool: list[int], size: int) -> list[tuple[str, str]]:
        return [_entry(draw, lo_pool, width_pool) for _ in range(draw(st.integers(1, size)))]

    distance = table([0, 0, 100, 200], [300, 500, 1000, 2000], 2)
    fov = table([-90, -45, -30, 0], [0, 30, 45, 90, 180], 2)
    pan = table([-180, -90, -45, 0, 45, 160], [0, 35, 45, 90, 135, 360], 3)
    return Sensor(
        name,
        [_row(r) for r in distance],  # type: ignore[arg-type]
        [_row(r) for r in fov],  # type: ignore[arg-type]
        [_row(r) for r in pan],  # type: ignore[arg-type]
    )


def _row(row: tuple[str, str]) -> object:
    from formation_env.scenario import CostEntry

    return CostEntry(row[0], row[1])  # type: ignore[arg-type]


MARKERS = ["red", "blue"]
"""Marker colours the extension strategies draw (robots may also carry none)."""


def marker_costs(draw: st.DrawFn) -> dict[str, str]:
    """A sensor's marker costs: some of the markers, ``inf`` among the costs."""
    return {m: draw(st.sampled_from(COSTS)) for m in MARKERS if draw(st.booleans())}


@st.composite
def scenarios(
    draw: st.DrawFn,
    min_robots: int = 2,
    max_robots: int = 6,
    max_sensors: int = 2,
    extensions: bool = False,
) -> Scenario:
    """Small random scenarios on a 100 mm grid.

    With ``extensions``, robots may carry markers, sensors price them (``inf``
    among the costs), the marker weight varies, and robot types may not
    reverse, may not lead and may have a lead cost; at least one robot may lead.
    """
    n = draw(st.integers(min_robots, max_robots))
    cells = draw(
        st.lists(
            st.tuples(st.integers(-4, 4), st.integers(-4, 4)), min_size=n, max_size=n, unique=True
        )
    )
    type_count = draw(st.integers(1, 2))
    types = {}
    for t in range(type_count):
        k = draw(st.integers(1, max_sensors))
        kinds = tuple(draw(sensors(f"s{j}")) for j in range(k))
        extra: dict[str, object] = {}
        if extensions:
            kinds = tuple(dataclasses.replace(s, marker_costs=marker_costs(draw)) for s in kinds)
            extra = {
                "reverse": draw(st.booleans()),
                "can_lead": draw(st.booleans()),
                "lead_cost": Decimal(draw(st.sampled_from(["0", "0.1", "0.25", "1", "3", "-0.5"]))),
            }
        types[f"t{t}"] = RobotType(
            kinds,
            radius=draw(st.sampled_from([0, 0, 20, 60])),
            **extra,  # type: ignore[arg-type]
        )
    kinds_of = [f"t{draw(st.integers(0, type_count - 1))}" for _ in cells]
    if not any(types[t].can_lead for t in kinds_of):
        types[kinds_of[0]] = dataclasses.replace(types[kinds_of[0]], can_lead=True)
    markers = [None, *MARKERS]
    robots = tuple(
        Robot(
            f"r{i}",
            kinds_of[i],
            (x * 100, y * 100),
            draw(st.sampled_from(markers)) if extensions else None,
        )
        for i, (x, y) in enumerate(cells)
    )
    weights = AttributeWeights()
    if extensions:
        weights = AttributeWeights(marker=Decimal(draw(st.sampled_from(["1", "0.5", "2", "0"]))))
    return Scenario("random", types, Formation(robots), attribute_weights=weights)
