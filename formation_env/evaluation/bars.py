"""Which of the thesis's Chapter 5 figures the ``switching`` and ``fixed`` experiments redraw."""

from __future__ import annotations

from formation_env.evaluation.spec import Bar

__all__ = ["FIXED_BARS", "SWITCHING_BARS"]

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
