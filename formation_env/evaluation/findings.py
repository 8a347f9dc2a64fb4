"""What the thesis found in Chapter 5: the findings each experiment judges.

Each finding is an :class:`~.spec.Expectation` with the thesis's words and
its figure or table; the report (:mod:`.report`) says whether the simulation
agrees. Bearings follow the scenario format (positive to the left), so the
thesis's "right follower" of the diamond is Poli here and its "left" is Ubu.
"""

from __future__ import annotations

from formation_env.evaluation.spec import Better, Expectation

__all__ = [
    "COURSE_FINDINGS",
    "DIAGNOSIS_FINDINGS",
    "DISTANCE_MARGIN_MM",
    "FIXED_FINDINGS",
    "PERCENT_MARGIN",
    "SWITCHING_FINDINGS",
]

DISTANCE_MARGIN_MM = 50.0
"""Equivalence margin of Shayke's distance error, mm: a third of the thesis's
15 cm distance tolerance (Section 5.2), the smallest change of the mean error
that moves a sizeable share of steps across the tolerance."""

PERCENT_MARGIN = 10.0
"""Equivalence margin of a percentage of time, in percentage points: a tenth of
the scale, i.e. 5 s of a 50 s course."""

_Cell = tuple[Better, float | None]
"""One cell of a thesis table: the direction and the thesis's p-value (None: not printed)."""


def _cells(
    metric: str,
    source: str,
    text: str,
    cells: dict[int | None, _Cell],
    margin: float | None = None,
) -> tuple[Expectation, ...]:
    """One finding per cell of a thesis table (``None``: the table's "Total" row).

    A cell the thesis found not significant (p >= 0.05) is a "no difference"
    finding, judged by equivalence within ``margin``; a significant cell keeps
    its direction (``"differs"`` where the text gives none).
    """
    out = []
    for threshold, (better, p) in cells.items():
        shown = "" if p is None else f", p = {p:.2g}"
        where_text = "total" if threshold is None else f"{threshold} consecutive losses"
        significant = p is None or p < 0.05
        judged: Better = better if significant else "same"
        out.append(
            Expectation(
                metric,
                "static",
                "dynamic",
                judged,
                f"{text} ({source}, {where_text}{shown})",
                () if threshold is None else (("big_loss", threshold),),
                significant=significant,
                margin=margin if judged == "same" else None,
                split=False,
            )
        )
    return tuple(out)


SWITCHING_FINDINGS: tuple[Expectation, ...] = (
    *_cells(
        "shayke_leader_distance_error_mm",
        "Fig. 5.8, Table 5.2",
        "no unequivocal improvement in Shayke's distance to the leader",
        {
            4: ("lower", 0.670),
            20: ("differs", 0.0382),
            40: ("lower", 0.870),
            None: ("lower", 0.736),
        },
        DISTANCE_MARGIN_MM,
    ),
    *_cells(
        "shayke_leader_angle_error_deg",
        "Fig. 5.9, Table 5.2",
        "smaller angle error to the leader",
        {
            4: ("lower", 0.0085),
            20: ("lower", 4.7e-4),
            40: ("lower", 1.3e-5),
            None: ("lower", 1.5e-8),
        },
    ),
    *_cells(
        "shayke_leader_position_error_mm",
        "Fig. 5.11",
        "significantly smaller placement error of Shayke under all three thresholds",
        {4: ("lower", None), 20: ("lower", None), 40: ("lower", None)},
    ),
    *_cells(
        "course_time_s",
        "Fig. 5.12, Table 5.3",
        "shorter time to finish the course",
        {
            4: ("lower", 9.2e-6),
            20: ("lower", 1.0e-7),
            40: ("lower", 2.7e-5),
            None: ("lower", 5e-13),
        },
    ),
    *_cells(
        "connected_pct",
        "Fig. 5.13",
        "the group stays connected longer",
        {None: ("higher", 2.4e-15)},
    ),
    *_cells(
        "formation_pct_distance",
        "Fig. 5.14-a, Table 5.4",
        "formation kept longer in distance",
        {
            4: ("higher", 0.129),
            20: ("higher", 6.3e-4),
            40: ("higher", 0.044),
            None: ("higher", 6.1e-5),
        },
        PERCENT_MARGIN,
    ),
    *_cells(
        "formation_pct_angle",
        "Fig. 5.14-b, Table 5.4",
        "formation kept longer in angle",
        {
            4: ("higher", 2.9e-6),
            20: ("higher", 1.5e-4),
            40: ("higher", 3.7e-5),
            None: ("higher", None),
        },
    ),
    *_cells(
        "formation_pct_both",
        "Fig. 5.14-c, Table 5.4",
        "formation kept longer in distance and angle",
        {
            4: ("higher", 1e-7),
            20: ("higher", 8.5e-6),
            40: ("higher", 3.9e-6),
            None: ("higher", None),
        },
    ),
    *_cells(
        "switches",
        "Table 5.5",
        "fewer calls to the switching procedure",
        {
            4: ("lower", 1.9e-5),
            20: ("lower", 9.9e-8),
            40: ("lower", 3.0e-6),
            None: ("lower", 6.7e-13),
        },
    ),
)
"""The thesis's Section 5.2 findings, one per cell of its Tables 5.2-5.5 and Figures 5.11 and
5.13 (Table 5.4 prints the angle and both totals as 0.0000000: p < 5e-8), and what Figures
5.10 and 5.13 show of ``dynamic`` across the thresholds."""

SWITCHING_FINDINGS += (
    Expectation(
        "connected_pct",
        4,
        40,
        "same",
        "with switching, the time connected 'essentially remains constant despite the "
        "significant change in the environmental conditions' (Fig. 5.13; margin 10 points)",
        (("policy", "dynamic"),),
        significant=False,
        margin=PERCENT_MARGIN,
        split=False,
        compare="big_loss",
    ),
    Expectation(
        "shayke_leader_position_error_mm",
        4,
        40,
        "same",
        "the dynamic control graph yields results 'more consistent across the experimental "
        "conditions' (Fig. 5.10; Shayke's placement error, margin 50 mm)",
        (("policy", "dynamic"),),
        significant=False,
        margin=DISTANCE_MARGIN_MM,
        split=False,
        compare="big_loss",
    ),
)


_TRIANGLE = (("formation", "triangle"),)
_DIAMOND = (("formation", "diamond"),)

FIXED_FINDINGS: tuple[Expectation, ...] = (
    Expectation(
        "shayke_position_error_mm",
        "Gavri",
        "Poli",
        "higher",
        "Shayke's position error grows when it follows Poli: 6.65 vs 26 cm (Fig. 5.5-a, p < 3e-12)",
        _TRIANGLE,
    ),
    Expectation(
        "shayke_little_losses",
        "Gavri",
        "Poli",
        "higher",
        "following the leader gives fewer losses (Fig. 5.7-a)",
        _TRIANGLE,
        significant=False,
    ),
    Expectation(
        "shayke_big_losses",
        "Gavri",
        "Poli",
        "higher",
        "following the leader gives fewer losses (Fig. 5.7-a)",
        _TRIANGLE,
        significant=False,
    ),
    Expectation(
        "position_error_mm",
        "Gavri",
        "Ubu",
        "higher",
        "the mean position error of the followers looked smallest with Shayke on the leader "
        "(Fig. 5.5-b; the thesis explains it is misleading: the shape was kept better on Ubu)",
        _DIAMOND,
        significant=False,
    ),
    Expectation(
        "shayke_big_losses",
        "Ubu",
        "Gavri",
        "higher",
        "Shayke lost its target least on Ubu (10°), then on the leader (20°) (Fig. 5.7-b)",
        _DIAMOND,
        significant=False,
    ),
    Expectation(
        "shayke_big_losses",
        "Gavri",
        "Poli",
        "higher",
        "... and most on Poli (50°) (Fig. 5.7-b)",
        _DIAMOND,
        significant=False,
    ),
)

FIXED_FINDINGS += (
    Expectation(
        "poli_position_error_mm",
        "Gavri",
        "Poli",
        "same",
        "Poli's position error hardly changes, as its monitoring rule does not: 7.7 vs 5.3 cm "
        "(Section 5.1, Fig. 5.5-a; margin 50 mm)",
        _TRIANGLE,
        significant=False,
        margin=DISTANCE_MARGIN_MM,
    ),
    Expectation(
        "shayke_leader_offset_x_mm",
        "Ubu",
        "Gavri",
        "higher",
        "following the leader itself, Shayke loses it intermittently and moves too close to it "
        "(Section 5.1, Fig. 5.6-b): it sits further forward than when it follows Ubu",
        _DIAMOND,
        significant=False,
    ),
    *(
        Expectation(
            "shayke_leader_position_error_mm",
            "Gavri",
            other,
            "lower",
            "the diamond keeps its shape better when Shayke monitors the leader indirectly "
            f"(Fig. 5.6-b, the thesis's conclusion): Shayke on {other}",
            _DIAMOND,
            significant=False,
        )
        for other in ("Ubu", "Poli")
    ),
)


_COURSE_METRICS: tuple[tuple[str, Better, str], ...] = (
    ("connected_pct", "higher", "connected longer"),
    ("course_time_s", "lower", "finishes sooner"),
    ("formation_pct_both", "higher", "formation kept longer"),
    ("switches", "lower", "fewer switches"),
)

COURSE_FINDINGS: tuple[Expectation, ...] = (
    tuple(
        Expectation(
            metric,
            "static",
            "dynamic",
            better,
            f"as on the straight course: {text} (beyond the thesis)",
            (("course", course),),
        )
        for course in ("turns", "obstacles")
        for metric, better, text in _COURSE_METRICS
    )
    + tuple(
        Expectation(
            "disagreements",
            "dynamic",
            variant,
            "lower",
            "acknowledged or coordinated "
            "switching leaves robots with different graphs less often under message loss "
            "(beyond the thesis)",
            significant=False,
        )
        for variant in ("dynamic-ack", "centralized")
    )
    + tuple(
        Expectation(
            "formation_pct_both",
            "dynamic",
            "dynamic + aids",
            "higher",
            "the formation aids keep the diamond in formation longer (beyond the thesis)",
            (("course", course),),
            significant=False,
        )
        for course in ("turns", "obstacles")
    )
)


DIAGNOSIS_FINDINGS: tuple[Expectation, ...] = (
    Expectation(
        "switches",
        "dynamic",
        "dynamic-diagnose",
        "lower",
        "diagnosis rules out every target a fault hides at once, so a robot stops trying "
        "them one after another (proposed in the thesis's Section 6; beyond the thesis)",
        significant=False,
    ),
    Expectation(
        "connected_pct",
        "dynamic",
        "dynamic-diagnose",
        "higher",
        "fewer futile switches keep the team connected longer (beyond the thesis)",
        significant=False,
    ),
)
"""What diagnosis should do (the thesis proposes it and did not measure it)."""
