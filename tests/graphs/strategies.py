"""Hypothesis strategies for small random scenarios, shared by the graph tests."""

from __future__ import annotations

from hypothesis import strategies as st

from formation_env.scenario import Formation, Robot, RobotType, Scenario, Sensor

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


@st.composite
def scenarios(
    draw: st.DrawFn, min_robots: int = 2, max_robots: int = 6, max_sensors: int = 2
) -> Scenario:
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
        types[f"t{t}"] = RobotType(
            tuple(draw(sensors(f"s{j}")) for j in range(k)),
            radius=draw(st.sampled_from([0, 0, 20, 60])),
        )
    robots = tuple(
        Robot(f"r{i}", f"t{draw(st.integers(0, type_count - 1))}", (x * 100, y * 100))
        for i, (x, y) in enumerate(cells)
    )
    return Scenario("random", types, Formation(robots))
