"""The modified sensor tables of thesis Section 5.1, which force one robot onto a chosen target.

Section 5.1 compares fixed control graphs that differ only in whom Shayke
follows. The thesis forced them by editing Shayke's sensor table: for the
triangle "the cost of panning in the range [50°, 90°] was 0.7, and infinity
anywhere else", for the diamond by "tweaking its associated cost table"
without saying how. :func:`with_pan` makes such a variant: the robot gets a
robot type of its own, a copy of its type with the pan table replaced.

Two departures from the letter of the thesis, both forced by the scenario
format (README, "Scenario format"):

* Signs are mirrored. The thesis's positive angles are to the right (its
  Section 5.1 puts Gavri "20 degrees to the right of Shayke" and pans right
  with positive pans); the format's bearings are positive to the *left*
  (REP 103), so the thesis's ``[50, 90]`` is ``[-90, -50]`` here.
* Coverage is pan ⊕ field of view. With the AIBO's ±35° field of view a pan
  of ``[-90, -50]`` still covers bearings down to -15°, so the leader at -20°
  stays reachable and the optimal graph would not change. ``[-90, -60]``
  (coverage ``[-125, -25]``) is the least round change that leaves the leader
  out and keeps Poli (-80° in the triangle, -50° in the diamond) in.

>>> graph = forced_graph(thesis_variant("triangle", "Poli"))
>>> graph["Shayke"], graph["Poli"]
('Poli', 'Gavri')
"""

from __future__ import annotations

import dataclasses
from decimal import Decimal

from formation_env.errors import ScenarioError
from formation_env.graphs.control import control_graph
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.intervals import Interval
from formation_env.presets import preset
from formation_env.scenario import CostEntry, Scenario, SensorTable

__all__ = ["THESIS_VARIANTS", "forced_graph", "thesis_variant", "with_pan"]

THESIS_VARIANTS: dict[tuple[str, str], tuple[str, str | None]] = {
    ("triangle", "Gavri"): ("aibo-triangle", None),
    ("triangle", "Poli"): ("aibo-triangle", "[-90, -60] 0.7"),
    ("diamond", "Gavri"): ("aibo-diamond", None),
    ("diamond", "Ubu"): ("aibo-diamond", "[20, 40] 0.2"),
    ("diamond", "Poli"): ("aibo-diamond", "[-90, -60] 0.7"),
}
"""``(formation, Shayke's target)`` -> (preset, Shayke's pan table or ``None``).

Pan rows are written ``"<interval> <cost>"`` and joined by ``|``; degrees,
positive to the left. In the diamond Shayke sees Ubu at +10°, Gavri at -20°
and Poli at -50°: ``[20, 40]`` covers ``[-15, 75]`` (Ubu only) and
``[-90, -60]`` covers ``[-125, -25]`` (Poli only). Unmodified, Shayke follows
the leader (all three edges weigh 1.1; the leader wins on hops)."""


def _pan_table(rows: str) -> SensorTable:
    entries = []
    for k, row in enumerate(rows.split("|")):
        try:
            interval, cost = row.strip().rsplit(" ", 1)
            entries.append(CostEntry(Interval.parse(interval, "pan"), Decimal(cost)))
        except (ValueError, ArithmeticError) as error:
            raise ScenarioError(
                f"pan[{k}]", f"expected '<interval> <cost>', got {row!r}"
            ) from error
    return SensorTable("pan", tuple(entries))


def with_pan(scenario: Scenario, robot: str, pan: str, name: str | None = None) -> Scenario:
    """``scenario`` with ``robot``'s sensors panning by the table ``pan`` instead.

    The robot gets a new robot type, ``<its type>-<robot lowercased>``, equal
    to its type except for every sensor's pan table; the other robots keep
    theirs (the thesis rendered Shayke "heterogeneous from its peers").

    Args:
        scenario: The scenario to modify.
        robot: Name of the robot whose table changes.
        pan: The new pan table, rows ``"<interval> <cost>"`` joined by ``|``
            (degrees, e.g. ``"[-90, -60] 0.7"``).
        name: Name of the new scenario (default ``<name>-<robot>-pan``).

    Raises:
        ScenarioError: ``robot`` is not in the scenario or ``pan`` is malformed.
    """
    index = scenario.formation.index(robot, "robot")
    old = scenario.formation.robots[index]
    kind = scenario.robot_types[old.type]
    table = _pan_table(pan)
    new_type = dataclasses.replace(
        kind, sensors=tuple(dataclasses.replace(s, pan=table) for s in kind.sensors)
    )
    type_name = f"{old.type}-{robot.lower()}"
    robots = list(scenario.formation.robots)
    robots[index] = dataclasses.replace(old, type=type_name)  # keeps its marker
    return dataclasses.replace(
        scenario,
        name=name or f"{scenario.name}-{robot.lower()}-pan",
        robot_types={**scenario.robot_types, type_name: new_type},
        formation=dataclasses.replace(scenario.formation, robots=tuple(robots)),
        description=f"{scenario.description} {robot} pans {pan} only.",
    )


def thesis_variant(formation: str, target: str) -> Scenario:
    """The AIBO ``formation`` ("triangle" or "diamond") in which Shayke follows ``target``.

    Raises:
        ScenarioError: No such variant (see :data:`THESIS_VARIANTS`).
    """
    key = (formation, target)
    if key not in THESIS_VARIANTS:
        known = ", ".join(f"{f}/{t}" for f, t in THESIS_VARIANTS)
        raise ScenarioError("variant", f"expected one of {known}, got {formation}/{target}")
    name, pan = THESIS_VARIANTS[key]
    base = preset(name)
    if pan is None:
        return base
    return with_pan(base, "Shayke", pan, f"{name}-shayke-{target.lower()}")


def forced_graph(scenario: Scenario) -> dict[str, str | None]:
    """Each robot's target in ``scenario``'s optimal control graph (``None``: the leader)."""
    graph = control_graph(monitoring_multigraph(scenario))
    out: dict[str, str | None] = dict.fromkeys(scenario.names)
    out.update({edge.follower: edge.target for edge in graph.edges()})
    return out
