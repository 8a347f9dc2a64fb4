"""Calibration: cost tables fitted to the simulated world's detection rates (thesis Chapter 6).

"The more accurately the costs reflect reality, the better the selecting of
a control graph" (Chapter 6). :func:`calibrate` measures how often each
sensor detects its target inside every row of its tables and writes the
scenario back with ``cost = -ln p`` fitted to those rates; costs then add
along an edge and a path as ``-ln`` of the probability that every link
detects in a frame.

* :mod:`~formation_env.calibration.measure`: the grid of sample points and the probe calls.
* :mod:`~formation_env.calibration.fit`: the weighted least-squares fit (pure numpy).
* :mod:`~formation_env.calibration.tables`: fitted costs written into a scenario.
* :mod:`~formation_env.calibration.run`: :func:`calibrate` and :class:`CalibrationResult`.
* :mod:`~formation_env.calibration.compare`: episodes of both scenarios, with the
  evaluation's statistics.
* :mod:`~formation_env.calibration.diagnostics`: both control graphs, and how much
  detection varies inside each row.
* :mod:`~formation_env.calibration.report`: the Markdown and JSON report.
"""

from __future__ import annotations

from formation_env.calibration.compare import Comparison, ComparisonRow, compare_scenarios
from formation_env.calibration.fit import SensorFit, fit_sensor
from formation_env.calibration.measure import SensorMeasurement
from formation_env.calibration.report import report_json, report_markdown, write_report
from formation_env.calibration.run import CalibrationResult, calibrate

__all__ = [
    "CalibrationResult",
    "Comparison",
    "ComparisonRow",
    "SensorFit",
    "SensorMeasurement",
    "calibrate",
    "compare_scenarios",
    "fit_sensor",
    "report_json",
    "report_markdown",
    "write_report",
]
