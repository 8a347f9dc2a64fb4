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

import os
import sys
from fractions import Fraction
from pathlib import Path
from typing import TYPE_CHECKING, Any

from formation_env.errors import ScenarioError
from formation_env.files import save_figure_file
from formation_env.graphs.artists import (
    _CONTROL_STYLE,
    CONTROL_EDGE,
    COVERAGE,
    LEADER,
    MONITORING_EDGE,
    ROBOT,
    _arrow,
    _draw_coverage,
    _draw_monitoring_edges,
    _draw_robots,
    _frame,
    _legend,
    format_weight,
)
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

DRAWING_FORMATS = ("png", "pdf", "svg")
"""The file formats :func:`save_drawing` writes, chosen by the file's suffix."""

_INSTALL_HINT = 'drawing needs matplotlib: pip install "formation-env[viz]"'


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
