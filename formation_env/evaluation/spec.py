"""What an experiment of the evaluation is: its trials, groups, figures and the thesis's findings.

:class:`Experiment` is the unit ``formation-env evaluate`` runs;
:class:`Expectation` is one direction the thesis reported, which the report
tests (:mod:`.report`); :class:`Bar` and :class:`FormationPlot` name figures
(:mod:`.figures`). The experiments themselves are in :mod:`.experiments`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

from formation_env.errors import ScenarioError
from formation_env.evaluation.stats import check_margin
from formation_env.evaluation.trials import Trial

__all__ = ["BETTER", "Bar", "Better", "Expectation", "Experiment", "FormationPlot"]

Better = Literal["lower", "higher", "same", "differs"]
"""What a finding says of the other side: lower, higher, no difference (within a
margin), or different in a direction the thesis does not give."""

BETTER: tuple[str, ...] = ("lower", "higher", "same", "differs")


@dataclass(frozen=True)
class Expectation:
    """One direction the thesis found: ``b`` against ``a`` on ``metric``.

    Attributes:
        metric: Row column compared.
        a: Reference value of the compared column (e.g. ``"static"``).
        b: The other value (e.g. ``"dynamic"``).
        better: ``"lower"`` / ``"higher"``: the thesis found ``b`` lower /
            higher than ``a``; ``"same"``: no difference (a cell the thesis
            found not significant, judged by equivalence within ``margin``);
            ``"differs"``: a significant difference whose direction the
            thesis does not give.
        thesis: What the thesis says, with its figure or table.
        where: Restrict to rows with these ``(column, value)`` pairs.
        significant: Whether the thesis tested the difference and found it
            significant (reported beside the verdict; the verdict's own rule
            is in :mod:`.report`).
        margin: For ``"same"``: the largest difference of means that counts
            as none, in the metric's unit, with its reason in ``thesis``.
        split: Judge per stratum of the experiment as well as in total
            (``False``: the total only, as for a thesis table's "Total" row).
        compare: The column whose values ``a`` and ``b`` are (``None``: the
            experiment's ``compare``), e.g. ``"big_loss"`` to compare two
            thresholds of one policy.
    """

    metric: str
    a: Any
    b: Any
    better: Better
    thesis: str
    where: tuple[tuple[str, Any], ...] = ()
    significant: bool = True
    margin: float | None = None
    split: bool = True
    compare: str | None = None

    def __post_init__(self) -> None:
        if self.better not in BETTER:
            raise ScenarioError("better", f"expected one of {list(BETTER)}, got {self.better!r}")
        if self.better == "same":  # a "no difference" finding is judged within its margin
            check_margin(self.margin)


@dataclass(frozen=True)
class Bar:
    """One bar-chart figure: ``metric`` per condition with 95% intervals."""

    stem: str
    metric: str
    title: str
    ylabel: str
    x: str | None = None
    where: tuple[tuple[str, Any], ...] = ()


@dataclass(frozen=True)
class FormationPlot:
    """One average-formation figure (the analogue of Figures 5.6 and 5.10).

    Attributes:
        stem: File name without ``.png``.
        scenario: Preset whose formation gives the robots and their ideal places.
        title: Figure title.
        by: Columns whose values are the plotted conditions.
        panels: A column with one panel per value, or ``None``.
        where: Restrict to rows with these ``(column, value)`` pairs.
        robots: The order in which robots are joined into an outline
            (``()``: the scenario's order).
    """

    stem: str
    scenario: str
    title: str
    by: tuple[str, ...]
    panels: str | None = None
    where: tuple[tuple[str, Any], ...] = ()
    robots: tuple[str, ...] = ()


@dataclass(frozen=True)
class Experiment:
    """An experiment: how to build its trials, group them, draw and judge them.

    Attributes:
        name: Its name on the command line.
        title: A heading for the report.
        about: A paragraph on what it re-runs and how.
        build: ``(trials per condition, first seed) -> trials``.
        by: Columns that define a condition.
        compare: The column whose values are compared (Welch tests).
        strata: Columns the report splits its tables by (``()``: one table).
        bars: Bar charts.
        expectations: What the thesis found.
        formations: Average-formation figures.
        graphs: Presets whose control graphs are drawn and tabulated.
    """

    name: str
    title: str
    about: str
    build: Callable[[int, int], list[Trial]]
    by: tuple[str, ...]
    compare: str
    strata: tuple[str, ...] = ()
    bars: tuple[Bar, ...] = ()
    expectations: tuple[Expectation, ...] = ()
    formations: tuple[FormationPlot, ...] = ()
    graphs: tuple[str, ...] = ()

    def trials(self, trials: int = 15, seed: int = 0) -> list[Trial]:
        """The trials, ``trials`` per condition with seeds ``seed, seed + 1, ...``.

        Raises:
            ScenarioError: ``trials`` below 0 or ``seed`` not a whole number.
        """
        for name, value in (("trials", trials), ("seed", seed)):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise ScenarioError(name, f"expected a whole number >= 0, got {value!r}")
        return self.build(trials, seed)
