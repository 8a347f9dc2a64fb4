"""What the thesis found in Chapter 5, and which of its figures each experiment redraws.

Each finding is an :class:`~.spec.Expectation` with the thesis's words and
its figure or table; the report (:mod:`.report`) says whether the simulation
agrees. Bearings follow the scenario format (positive to the left), so the
thesis's "right follower" of the diamond is Poli here and its "left" is Ubu.
"""

from __future__ import annotations

from formation_env.evaluation.spec import Bar, Better, Expectation

__all__ = [
    "COURSE_FINDINGS",
    "FIXED_BARS",
    "FIXED_FINDINGS",
    "SWITCHING_BARS",
    "SWITCHING_FINDINGS",
]

SWITCHING_FINDINGS: tuple[Expectation, ...] = (
    Expectation(
        "shayke_leader_distance_error_mm",
        "static",
        "dynamic",
        "same",
        "no unequivocal improvement in Shayke's distance to the leader (Fig. 5.8, Table 5.2: "
        "total p = 0.74)",
        significant=False,
    ),
    Expectation(
        "shayke_leader_angle_error_deg",
        "static",
        "dynamic",
        "lower",
        "smaller angle error to the leader (Fig. 5.9, Table 5.2: total p = 1.5e-8)",
    ),
    Expectation(
        "shayke_leader_position_error_mm",
        "static",
        "dynamic",
        "lower",
        "significantly smaller placement error of Shayke under all three thresholds (Fig. 5.11)",
    ),
    Expectation(
        "course_time_s",
        "static",
        "dynamic",
        "lower",
        "shorter time to finish the course (Fig. 5.12, Table 5.3: total p = 5e-13)",
    ),
    Expectation(
        "connected_pct",
        "static",
        "dynamic",
        "higher",
        "the group stays connected longer, and about equally at every threshold "
        "(Fig. 5.13: p = 2.4e-15)",
    ),
    Expectation(
        "formation_pct_distance",
        "static",
        "dynamic",
        "higher",
        "formation kept longer in distance (Fig. 5.14-a, Table 5.4: total p = 6e-5)",
    ),
    Expectation(
        "formation_pct_angle",
        "static",
        "dynamic",
        "higher",
        "formation kept longer in angle (Fig. 5.14-b, Table 5.4: total p < 1e-7)",
    ),
    Expectation(
        "formation_pct_both",
        "static",
        "dynamic",
        "higher",
        "formation kept longer in both (Fig. 5.14-c, Table 5.4: total p < 1e-7)",
    ),
    Expectation(
        "switches",
        "static",
        "dynamic",
        "lower",
        "fewer calls to the switching procedure (Table 5.5: total p = 6.7e-13)",
    ),
)

SWITCHING_BARS: tuple[Bar, ...] = (
    Bar(
        "fig5_8_distance_error",
        "shayke_leader_distance_error_mm",
        "Shayke's distance error to the leader (Fig. 5.8)",
        "mm",
        "big_loss",
    ),
    Bar(
        "fig5_9_angle_error",
        "shayke_leader_angle_error_deg",
        "Shayke's angle error to the leader (Fig. 5.9)",
        "deg",
        "big_loss",
    ),
    Bar(
        "fig5_11_position_error",
        "shayke_leader_position_error_mm",
        "Shayke's placement error relative to the leader (Fig. 5.11)",
        "mm",
        "big_loss",
    ),
    Bar(
        "fig5_12_course_time",
        "course_time_s",
        "Time to complete the course (Fig. 5.12)",
        "s",
        "big_loss",
    ),
    Bar(
        "fig5_13_connected",
        "connected_pct",
        "Time the group remained connected (Fig. 5.13)",
        "%",
        "big_loss",
    ),
    Bar(
        "fig5_14a_formation_distance",
        "formation_pct_distance",
        "Formation kept: distance (Fig. 5.14-a)",
        "% of follower-steps",
        "big_loss",
    ),
    Bar(
        "fig5_14b_formation_angle",
        "formation_pct_angle",
        "Formation kept: angle (Fig. 5.14-b)",
        "% of follower-steps",
        "big_loss",
    ),
    Bar(
        "fig5_14c_formation_both",
        "formation_pct_both",
        "Formation kept: both (Fig. 5.14-c)",
        "% of follower-steps",
        "big_loss",
    ),
    Bar(
        "switches", "switches", "Calls to the switching procedure (Table 5.5)", "count", "big_loss"
    ),
    Bar("shayke_big_losses", "shayke_big_losses", "Shayke's big losses", "count", "big_loss"),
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

FIXED_BARS: tuple[Bar, ...] = tuple(
    Bar(
        f"fig5_5_{f}_position_error_{r.lower()}",
        f"{r.lower()}_position_error_mm",
        f"{r}'s position error, {f} (Fig. 5.5)",
        "mm",
        None,
        ((("formation", f)),),
    )
    for f, robots in (("triangle", ("Poli", "Shayke")), ("diamond", ("Ubu", "Poli", "Shayke")))
    for r in robots
) + tuple(
    Bar(
        f"fig5_7_{f}_{kind}_losses",
        f"shayke_{kind}_losses",
        f"Shayke's {kind} losses, {f} (Fig. 5.7)",
        "count",
        None,
        ((("formation", f)),),
    )
    for f in ("triangle", "diamond")
    for kind in ("little", "big")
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
