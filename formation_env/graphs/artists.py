"""Pieces of a graph drawing: robot bodies, labelled arrows, coverage wedges, frame and legend.

Each piece draws one kind of matplotlib artist for a
:class:`~formation_env.graphs.multigraph.MonitoringMultigraph` into given
axes, in the style shared by every drawing, and tags it with a ``gid``
(:data:`CONTROL_EDGE`, :data:`LEADER`, ...). The pieces are kept apart from
:mod:`formation_env.graphs.drawing`, whose public functions choose which
pieces a drawing has, make its axes and save it to a file, and which
re-exports the ``gid`` names and :func:`format_weight`. matplotlib is imported
inside each piece, which runs only after the drawing functions have checked
that it is installed.

Example:
    >>> format_weight(0.5), CONTROL_EDGE
    ('0.5', 'control-edge')
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from formation_env.graphs.multigraph import MonitoringMultigraph

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes

__all__ = ["CONTROL_EDGE", "COVERAGE", "LEADER", "MONITORING_EDGE", "ROBOT", "format_weight"]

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
