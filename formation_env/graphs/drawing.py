"""Drawings of monitoring multi-graphs and control graphs, as in thesis Figures 5.16-5.18.

Robots are circles of their body radius (a dot when the radius is 0) at their
formation places, coloured by robot type and named. Each follower has an arrow
to its target labelled with the sensor and the edge weight ("s4 0.5"); the
leader wears a red ring (a red star at radius 0) and is named in the title and
the legend. Optionally the whole monitoring multi-graph (Section 3.1) is drawn
faintly underneath, and each follower's coverage is outlined: one wedge per
pan and field-of-view entry of a sensor, spanning the arc ``P + F`` from the
robot's heading (+x) between the least and the greatest distance of its table.

x, the direction of movement, points right and y (the robots' left) up, at
equal scales, so bearings read counterclockwise as in the scenario. matplotlib
is imported only when something is drawn. Artists carry a ``gid``
(:data:`CONTROL_EDGE`, :data:`LEADER`, ...) so that tests and callers can find them.

Example:
    >>> from matplotlib.figure import Figure
    >>> from formation_env.graphs.control import control_graph
    >>> from formation_env.graphs.multigraph import monitoring_multigraph
    >>> from formation_env.presets import preset
    >>> cg = control_graph(monitoring_multigraph(preset("aibo-diamond")))
    >>> ax = draw_control_graph(cg, Figure().add_subplot(), coverage=True)
    >>> len([p for p in ax.patches if p.get_gid() == CONTROL_EDGE])
    3
"""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Sequence
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Any

from formation_env.errors import ScenarioError
from formation_env.files import save_figure_file
from formation_env.graphs.control import ControlGraph, resolve_robot
from formation_env.graphs.multigraph import MonitoringMultigraph

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

__all__ = [
    "CONTROL_EDGE",
    "COVERAGE",
    "DRAWING_FORMATS",
    "LEADER",
    "MONITORING_EDGE",
    "ROBOT",
    "draw_control_graph",
    "draw_multigraph",
    "format_weight",
    "save_drawing",
]

CONTROL_EDGE = "control-edge"
"""``gid`` of each follower -> target arrow (a patch in ``ax.patches``)."""
MONITORING_EDGE = "monitoring-edge"
"""``gid`` of each monitoring multi-graph arrow (one per monitoring pair)."""
LEADER = "leader"
"""``gid`` of the leader's ring (a patch) or star (a line, for radius 0)."""
ROBOT = "robot"
"""``gid`` of each robot body."""
COVERAGE = "coverage"
"""``gid`` of each coverage wedge."""

DRAWING_FORMATS = ("png", "pdf", "svg")
"""The file formats :func:`save_drawing` writes, chosen by the file's suffix."""

_INSTALL_HINT = 'drawing needs matplotlib: pip install "formation-env[viz]"'
_LEADER_COLOUR = "crimson"
_TYPE_COLOURS = ("tab:blue", "tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:olive")
_COVERAGE_COLOURS = ("tab:red", *_TYPE_COLOURS, "tab:pink", "tab:cyan")
_CONTROL_STYLE: dict[str, Any] = {
    "color": "0.15",
    "lw": 1.4,
    "alpha": 1.0,
    "zorder": 5,
    "gid": CONTROL_EDGE,
}
_FAINT_STYLE: dict[str, Any] = {
    "color": "0.6",
    "lw": 0.8,
    "alpha": 0.45,
    "zorder": 2,
    "gid": MONITORING_EDGE,
}
_MULTI_STYLE: dict[str, Any] = {
    "color": "0.3",
    "lw": 0.8,
    "alpha": 0.9,
    "zorder": 2,
    "gid": MONITORING_EDGE,
}
_WEDGE_STYLE: dict[str, Any] = {"lw": 0.8, "ls": "--", "zorder": 1, "gid": COVERAGE}
_BULGE = 0.12
"""Curvature of multi-graph arrows (``arc3`` rad), so that opposite arrows part."""
_NAME_TEXT: dict[str, Any] = {"ha": "center", "va": "center", "fontsize": 8, "zorder": 6}
_LABEL_BOX = {"boxstyle": "round,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.75}
_LABEL_TEXT: dict[str, Any] = {"textcoords": "offset points", "zorder": 7, "bbox": _LABEL_BOX}


def _matplotlib() -> Any:
    """Import matplotlib, with an install hint when it is missing."""
    try:
        import matplotlib
    except ImportError as exc:
        raise ImportError(_INSTALL_HINT) from exc
    return matplotlib


def _new_axes() -> Axes:
    """A fresh pyplot figure's axes; the Agg backend when there is no display."""
    matplotlib = _matplotlib()
    display = os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    headless = sys.platform.startswith("linux") and not display
    if headless and "MPLBACKEND" not in os.environ and "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(figsize=(7.5, 6))
    return ax


def format_weight(weight: Fraction | float) -> str:
    """A weight as a short decimal: ``11/10`` as ``1.1``, ``1`` as ``1``, ``1/3`` as ``0.333``."""
    text = f"{float(weight):.3f}".rstrip("0").rstrip(".")
    return "0" if text == "-0" else text


def _colours(mg: MonitoringMultigraph) -> dict[str, str]:
    """A colour per robot type present in the formation, in the scenario's order of types."""
    used = {r.type for r in mg.scenario.robots}
    types = [t for t in mg.scenario.robot_types if t in used]
    return {t: _TYPE_COLOURS[i % len(_TYPE_COLOURS)] for i, t in enumerate(types)}


def _radius(mg: MonitoringMultigraph, robot: int) -> float:
    return float(mg.scenario.robot_type(robot).radius)


def _span(mg: MonitoringMultigraph) -> float:
    """Size of the formation (the larger side of its bounding box), never 0."""
    pos = mg.geometry.positions
    size = float((pos.max(axis=0) - pos.min(axis=0)).max())
    return max(size, 4 * max(_radius(mg, i) for i in range(mg.num_robots)), 1.0)


def _draw_robots(ax: Axes, mg: MonitoringMultigraph, leader: int | None, names: bool) -> None:
    from matplotlib.patches import Circle

    colours = _colours(mg)
    for i, robot in enumerate(mg.scenario.robots):
        x, y = mg.geometry.positions[i].tolist()
        r = _radius(mg, i)
        colour = colours[robot.type]
        if r > 0:
            body = Circle((x, y), r, fc=colour, ec="black", alpha=0.35, zorder=3, gid=ROBOT)
            ax.add_patch(body)
        else:
            ax.plot([x], [y], "o", color=colour, markersize=9, zorder=3, gid=ROBOT)
        if i == leader and r > 0:
            ring = Circle((x, y), 1.22 * r, fill=False, ec=_LEADER_COLOUR, lw=2.5, zorder=4)
            ring.set_gid(LEADER)
            ax.add_patch(ring)
        elif i == leader:
            ax.plot([x], [y], "*", color=_LEADER_COLOUR, markersize=18, zorder=4, gid=LEADER)
        if names:
            dy = 0.0 if r > 0 else 0.04 * _span(mg)
            weight = "bold" if i == leader else "normal"
            ax.annotate(robot.name, (x, y + dy), fontweight=weight, **_NAME_TEXT)


def _arrow(
    ax: Axes, mg: MonitoringMultigraph, v: int, u: int, style: dict[str, Any], label: str | None
) -> None:
    """An arrow from robot ``v``'s body to robot ``u``'s, and a label beside its middle."""
    from matplotlib.patches import FancyArrowPatch

    rad = _BULGE if style["gid"] == MONITORING_EDGE else 0.0
    (x0, y0), (x1, y1) = mg.geometry.positions[[v, u]].tolist()
    length = math.hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    r0, r1 = (min(_radius(mg, i) + 0.01 * _span(mg), 0.4 * length) for i in (v, u))
    start, end = (x0 + r0 * ux, y0 + r0 * uy), (x1 - r1 * ux, y1 - r1 * uy)
    curve = f"arc3,rad={rad}"
    ax.add_patch(
        FancyArrowPatch(
            start, end, arrowstyle="-|>", mutation_scale=12, connectionstyle=curve, **style
        )
    )
    if not label:
        return
    # Middle of matplotlib's arc3 curve (exact at equal aspect): mid + rad/2 * (dy, -dx). The
    # label sits beside it, on the side the curve bulges to (the right), or the left when straight.
    dx, dy = end[0] - start[0], end[1] - start[1]
    mx, my = (start[0] + end[0]) / 2 + rad / 2 * dy, (start[1] + end[1]) / 2 - rad / 2 * dx
    px, py = (uy, -ux) if rad > 0 else (-uy, ux)
    ha = "left" if px > 0.35 else "right" if px < -0.35 else "center"
    va = "bottom" if py > 0.35 else "top" if py < -0.35 else "center"
    text: dict[str, Any] = {
        **_LABEL_TEXT,
        "ha": ha,
        "va": va,
        "fontsize": 7 if rad == 0 else 6,
        "color": style["color"],
    }
    ax.annotate(label, (mx, my), xytext=(4 * px, 4 * py), **text)


def _draw_monitoring_edges(ax: Axes, mg: MonitoringMultigraph, faint: bool, labels: bool) -> None:
    """One curved arrow per monitoring pair, labelled with every sensor that covers it."""
    by_pair: dict[tuple[int, int], list[str]] = {}
    for s, t, edge in zip(mg.source.tolist(), mg.target.tolist(), mg.edges(), strict=True):
        by_pair.setdefault((s, t), []).append(f"{edge.sensor} {format_weight(edge.weight)}")
    for (s, t), texts in by_pair.items():
        label = ", ".join(texts) if labels else None
        _arrow(ax, mg, s, t, _FAINT_STYLE if faint else _MULTI_STYLE, label)


def _draw_coverage(ax: Axes, mg: MonitoringMultigraph, robot: int, sensors: Sequence[int]) -> None:
    """Wedges of the arcs ``P + F`` of some of ``robot``'s sensors, heading +x."""
    from matplotlib.colors import to_rgb
    from matplotlib.patches import Wedge

    rgb = to_rgb(_COVERAGE_COLOURS[robot % len(_COVERAGE_COLOURS)])
    style = dict(_WEDGE_STYLE, fc=(*rgb, 0.04), ec=(*rgb, 0.7))
    x, y = mg.geometry.positions[robot].tolist()
    for k in sensors:
        sensor = mg.scenario.robot_type(robot).sensors[k]
        distances = [d.range for d in sensor.distance.usable]
        near = float(min((d.lo for d in distances), default=0))
        far = min(float(max((d.hi for d in distances), default=0)), 1.5 * _span(mg))
        if far <= near:
            continue
        for p in sensor.pan.usable:
            for f in sensor.field_of_view.usable:
                arc = p.range + f.range
                lo, hi = (float(arc.lo), float(arc.hi)) if arc.hi - arc.lo < 360 else (0.0, 360.0)
                ax.add_patch(Wedge((x, y), far, lo, hi, width=far - near, **style))


def _frame(ax: Axes, mg: MonitoringMultigraph, title: str) -> None:
    """Limits around the formation, equal aspect, labelled axes with units, title."""
    pos = mg.geometry.positions
    margin = max(1.4 * max(_radius(mg, i) for i in range(mg.num_robots)), 0.12 * _span(mg))
    (x0, y0), (x1, y1) = pos.min(axis=0).tolist(), pos.max(axis=0).tolist()
    ax.set_xlim(x0 - margin, x1 + margin)
    ax.set_ylim(y0 - margin, y1 + margin)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel(f"x ({mg.scenario.length_unit}), forward")
    ax.set_ylabel(f"y ({mg.scenario.length_unit}), left")
    ax.set_title(title, fontsize=10)
    ax.grid(True, lw=0.3, alpha=0.5)


def _legend(
    ax: Axes, mg: MonitoringMultigraph, leader: int | None, extra: Sequence[Artist]
) -> None:
    """Legend right of the axes: robot types, the leader, then ``extra``."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles: list[Artist] = [
        Patch(fc=c, ec="black", alpha=0.35, label=t) for t, c in _colours(mg).items()
    ]
    if leader is not None:
        ring = Line2D([], [], ls="none", marker="o", markersize=12, mfc="none", mew=2.5)
        ring.set(mec=_LEADER_COLOUR, label=f"leader {mg.names[leader]}")
        handles.append(ring)
    handles.extend(extra)
    ax.legend(
        handles=handles, loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False
    )


def draw_control_graph(
    control_graph: ControlGraph,
    ax: Axes | None = None,
    *,
    multigraph_edges: bool = False,
    coverage: bool = False,
    all_sensors: bool = False,
    labels: bool = True,
    legend: bool = True,
    title: str | None = None,
) -> Axes:
    """Draw a control graph: robots, follower -> target arrows and the leader (Section 3.2).

    Args:
        control_graph: The graph (individual, social or given; an illegal one
            is drawn too, with "not legal" in its title).
        ax: Axes to draw into; a new pyplot figure when ``None``.
        multigraph_edges: Also draw the whole monitoring multi-graph faintly underneath.
        coverage: Outline each follower's coverage wedges for the sensor it uses.
        all_sensors: With ``coverage``, outline every sensor of each follower.
        labels: Write robot names, and "sensor weight" beside each arrow.
        legend: Add a legend (robot types, leader, edges) right of the axes.
        title: Title; by default the scenario, objective, leader and total cost.

    Returns:
        The axes drawn into; each arrow has ``gid`` :data:`CONTROL_EDGE`.
    """
    _matplotlib()
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    ax = _new_axes() if ax is None else ax
    cg, mg = control_graph, control_graph.multigraph
    extra: list[Artist] = [
        Line2D([], [], color="0.15", lw=1.4, label="follower → target\n(sensor weight)")
    ]
    if multigraph_edges:
        _draw_monitoring_edges(ax, mg, faint=True, labels=False)
        extra.append(Line2D([], [], color="0.6", lw=0.8, label="monitoring edge"))
    if coverage:
        for v, k in enumerate(cg.sensor):
            every = range(len(mg.scenario.robot_type(v).sensors))
            if v != cg.leader:
                _draw_coverage(ax, mg, v, every if all_sensors else [] if k is None else [k])
        what = "all sensors' coverage" if all_sensors else "coverage of the sensor used"
        extra.append(Patch(fc="none", ec="0.4", ls="--", label=what))
    _draw_robots(ax, mg, cg.leader, labels)
    for v, (u, k, w) in enumerate(zip(cg.target, cg.sensor, cg.weight_units, strict=True)):
        if u is not None and k is not None and w is not None:
            text = f"{mg.sensor_name(v, k)} {format_weight(Fraction(w, mg.scale))}"
            _arrow(ax, mg, v, u, _CONTROL_STYLE, text if labels else None)
    if title is None:
        kind = (
            "control graph" if cg.objective == "given" else f"{cg.objective}-optimal control graph"
        )
        cost = format_weight(cg.total_cost)
        title = f"{mg.scenario.name}: {kind}\nleader {cg.leader_name}, total cost {cost}"
        title += "" if cg.legal else " (not legal)"
    _frame(ax, mg, title)
    if legend:
        _legend(ax, mg, cg.leader, extra)
    return ax


def draw_multigraph(
    multigraph: MonitoringMultigraph,
    ax: Axes | None = None,
    *,
    leader: int | str | None = None,
    labels: bool = True,
    legend: bool = True,
    title: str | None = None,
) -> Axes:
    """Draw the monitoring multi-graph (Section 3.1): one arrow per monitoring pair.

    Each arrow is labelled with every sensor that covers the pair and its
    weight ("s4 0.5, s5 0.6"); opposite arrows curve apart.

    Args:
        multigraph: The multi-graph.
        ax: Axes to draw into; a new pyplot figure when ``None``.
        leader: A robot (id or name) to mark as leader; by default the
            scenario's leader, if it names one.
        labels: Write robot names and edge labels.
        legend: Add a legend right of the axes.
        title: Title; by default the scenario's name and the edge count.

    Returns:
        The axes drawn into; each arrow has ``gid`` :data:`MONITORING_EDGE`.
    """
    _matplotlib()
    from matplotlib.lines import Line2D

    ax = _new_axes() if ax is None else ax
    mg = multigraph
    chosen = leader if leader is not None else mg.scenario.leader
    lead = None if chosen is None else resolve_robot(mg, chosen)
    _draw_monitoring_edges(ax, mg, faint=False, labels=labels)
    _draw_robots(ax, mg, lead, labels)
    _frame(ax, mg, title or f"{mg.scenario.name}: monitoring multi-graph, {mg.num_edges} edges")
    if legend:
        _legend(
            ax,
            mg,
            lead,
            [
                Line2D(
                    [], [], color="0.3", lw=0.8, label="monitor → monitored\n(sensor weight, ...)"
                )
            ],
        )
    return ax


def save_drawing(
    graph: ControlGraph | MonitoringMultigraph,
    path: str | os.PathLike[str],
    *,
    dpi: int = 120,
    **kwargs: Any,
) -> Path:
    """Draw a control graph (or a multi-graph) into a PNG, PDF or SVG file, atomically.

    The figure is rendered on an Agg canvas outside pyplot (no window, nothing
    left open) into a temporary file beside ``path``, which then replaces
    ``path``: a reader never sees a half-written file.

    Args:
        graph: A :class:`ControlGraph` (drawn by :func:`draw_control_graph`) or
            a :class:`MonitoringMultigraph` (by :func:`draw_multigraph`).
        path: Destination file; its suffix (``.png``, ``.pdf`` or ``.svg``)
            chooses the format. Its directory must exist.
        dpi: Resolution.
        **kwargs: Passed to the drawing function.

    Returns:
        The path written.

    Raises:
        ScenarioError: ``path`` has another suffix.
    """
    kind = Path(path).suffix.lower().lstrip(".")
    if kind not in DRAWING_FORMATS:
        raise ScenarioError("path", f"expected a .png, .pdf or .svg file, got {str(path)!r}")
    _matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=(7.5, 6))
    FigureCanvasAgg(figure)
    ax = figure.add_subplot()
    if isinstance(graph, ControlGraph):
        draw_control_graph(graph, ax, **kwargs)
    else:
        draw_multigraph(graph, ax, **kwargs)
    try:
        return save_figure_file(figure, Path(path), format=kind, dpi=dpi, bbox_inches="tight")
    finally:
        figure.clear()
