"""What the report reads off a calibration: both control graphs, and where a row hides variation.

:func:`control_graph_json` builds a scenario's control graph (or says why there
is none), :func:`same_graph` compares the hand-made and the calibrated ones,
and :func:`within_row` measures how much detection varies inside each row's
bracket, which one cost per row cannot express.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from formation_env.calibration.fit import SensorFit, corrected_rate
from formation_env.calibration.measure import SensorMeasurement
from formation_env.calibration.run import CalibrationResult
from formation_env.errors import FormationEnvError
from formation_env.evaluation.report import markdown_table
from formation_env.graphs.export import EDGE_COLUMNS, control_graph_to_json, edge_rows
from formation_env.scenario import ATTRIBUTES, Scenario

__all__ = ["SPREAD_HINT", "control_graph_json", "same_graph", "within_row"]

FloatArray = NDArray[np.float64]


def control_graph_json(scenario: Scenario) -> tuple[dict[str, Any] | None, str]:
    """The control graph of ``scenario`` as JSON (``None``: no legal one) and as Markdown."""
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.multigraph import monitoring_multigraph

    try:
        graph = control_graph(monitoring_multigraph(scenario))
    except FormationEnvError as error:
        return None, f"no control graph: {error}"
    head = f"leader {graph.leader_name}, total cost {float(graph.total_cost):.3f}"
    return control_graph_to_json(graph), head + "\n\n" + markdown_table(
        EDGE_COLUMNS, edge_rows(graph)
    )


def same_graph(result: CalibrationResult) -> bool | None:
    """Whether both scenarios choose the same leader and edges (``None``: one has no graph)."""
    hand, calibrated = (
        control_graph_json(result.original)[0],
        control_graph_json(result.scenario)[0],
    )
    if hand is None or calibrated is None:
        return None
    return _chosen(hand) == _chosen(calibrated)


def _chosen(graph: dict[str, Any]) -> tuple[str, list[tuple[str, str, str]]]:
    """The leader and the ``(follower, target, sensor)`` edges of a graph's JSON."""
    edges = [(e["follower"], e["target"], e["sensor"]) for e in graph["control_graph"]]
    return graph["leader"], edges


SPREAD_HINT = 0.3
"""Nats: a row whose :func:`within_row` variation exceeds this is flagged in the report."""


def within_row(measurement: SensorMeasurement, fit: SensorFit) -> dict[str, FloatArray]:
    """Per attribute and row, how much detection varies inside the row's bracket, nats.

    The residuals of ``-ln p`` are averaged per sample point of the attribute
    (over every other attribute and colour); a row's value is the RMS of its
    points' averages: 0 when detection is the same everywhere in the bracket,
    large when it changes along it (a fade inside one distance row), which
    one cost per row cannot express. NaN for a row without cells.
    """
    cells, detected, frames = measurement.cells()
    residuals = -np.log(corrected_rate(detected, frames)) - fit.predict(cells)
    grid = np.indices(measurement.rates.shape).reshape(4, -1).T
    kept = ~np.isnan(measurement.rates.reshape(-1))
    out = {}
    for axis, attribute in enumerate(ATTRIBUTES, start=1):
        rows = np.asarray(measurement.rows[attribute], dtype=np.intp)
        point = grid[kept, axis]
        sums = np.bincount(point, residuals, minlength=rows.size)
        counts = np.bincount(point, minlength=rows.size)
        means = np.divide(sums, counts, out=np.zeros(rows.size), where=counts > 0)
        size = fit.factor(attribute).size
        squares = np.bincount(rows, np.where(counts > 0, means**2, 0.0), minlength=size)
        used = np.bincount(rows, counts > 0, minlength=size)
        value = np.full(size, np.nan)
        np.divide(squares, used, out=value, where=used > 0)
        out[attribute] = np.sqrt(value)
    return out
