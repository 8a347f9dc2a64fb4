"""The experiments of thesis Chapter 5, as lists of trials, and what the thesis found in each.

An :class:`~.spec.Experiment` builds its :class:`~formation_env.evaluation.trials.Trial`
list for a number of trials per condition, says how its rows are grouped and
compared, which figures show them, and which directions the thesis reported
(:class:`~.spec.Expectation`), so that the report can say metric by metric whether
the simulation agrees.

=================  ==========================================================
``fixed``          Section 5.1: AIBO triangle (Shayke -> Gavri or -> Poli) and
                   diamond (Shayke -> Gavri, Ubu or Poli), fixed graphs forced
                   by Shayke's pan table (:mod:`.variants`), straight 6 m course.
``switching``      Section 5.2: the diamond, ``static`` vs ``dynamic``, big-loss
                   threshold 4, 20 and 40 frames, ``blob-bursts`` noise; the
                   protocol with ``adoption`` (the wait comes from it).
``courses``        Beyond the thesis: the ``switching`` comparison on the
                   ``turns`` and ``obstacles`` courses with ``dynamic-ack``,
                   ``centralized`` and ``dynamic + aids`` added and 10%
                   message loss.
``heterogeneous``  Section 5.3: control graphs of the 7-, 8- and 9-robot teams,
                   drawn and tabulated, each driven along ``straight-6m``
                   and ``turns``: fixed graph, switching, and switching
                   with the formation aids (``dynamic + aids``).
``diagnosis``      Beyond the thesis (its Chapter 6): ``dynamic`` against
                   ``dynamic-diagnose`` (failure diagnosis) under a stuck pan
                   and a colour-blind sensor, and with no fault, on the
                   diamond and the 8-robot square, ``blob-bursts`` noise.
=================  ==========================================================

Trial ``k`` of every condition has seed ``seed + k``: conditions see the same
seeds (common random numbers), as the thesis's trials shared one course.
"""

from __future__ import annotations

from typing import Any

from formation_env.errors import ScenarioError
from formation_env.evaluation.bars import FIXED_BARS, SWITCHING_BARS
from formation_env.evaluation.findings import (
    COURSE_FINDINGS,
    DIAGNOSIS_FINDINGS,
    FIXED_FINDINGS,
    SWITCHING_FINDINGS,
)
from formation_env.evaluation.spec import Bar, Expectation, Experiment, FormationPlot
from formation_env.evaluation.trials import Trial
from formation_env.evaluation.variants import THESIS_VARIANTS, thesis_variant

__all__ = [
    "AIDED",
    "COURSE_POLICIES",
    "DIAGNOSIS_CONDITIONS",
    "EXPERIMENTS",
    "HETEROGENEOUS_COURSES",
    "HETEROGENEOUS_PRESETS",
    "THRESHOLDS",
    "experiment",
]

THRESHOLDS: tuple[int, ...] = (4, 20, 40)
"""Big-loss thresholds of Section 5.2, frames."""

HETEROGENEOUS_PRESETS: tuple[str, ...] = (
    "triangle-7-type3",
    "triangle-7-type4",
    "square-8-type1",
    "square-8-type3",
    "square-8-type4",
    "square-8-mixed",
    "stairs-9-type1",
    "stairs-9-type3",
    "stairs-9-type4",
    "stairs-9-type4-printed",
    "stairs-9-mixed",
)
"""The teams of Figures 5.16-5.18 (``square-8-type2`` has no legal graph), and
``stairs-9-type4`` under the other angle convention (type-4 pans as printed)."""


def _fixed(n: int, seed: int) -> list[Trial]:
    out = []
    for (formation, target), _ in THESIS_VARIANTS.items():
        scenario = thesis_variant(formation, target)
        for k in range(n):
            out.append(
                Trial(
                    f"{formation}/Shayke->{target}",
                    "static",
                    scenario,
                    "straight-6m",
                    seed + k,
                    big_loss=11,
                    noise="blob-bursts",
                    focus="Shayke",
                    all_robots=True,
                    labels=(("formation", formation), ("shayke_target", target)),
                )
            )
    return out


ADOPTION: tuple[tuple[str, Any], ...] = (("adoption", True),)
"""Protocol setting of ``switching`` and ``courses``: the team's wait comes from the
protocol (the leader waits until the new graph is adopted), not from a bare timer."""


def _switching(n: int, seed: int) -> list[Trial]:
    return [
        Trial(
            f"{policy}/{threshold}",
            policy,
            "aibo-diamond",
            "straight-6m",
            seed + k,
            big_loss=threshold,
            noise="blob-bursts",
            policy_params=ADOPTION,
            focus="Shayke",
            all_robots=True,
        )
        for threshold in THRESHOLDS
        for policy in ("static", "dynamic")
        for k in range(n)
    ]


COURSE_POLICIES: tuple[str, ...] = ("static", "dynamic", "dynamic-ack", "centralized")

AIDED = "dynamic + aids"
"""The ``baseline`` of the heterogeneous trials that run ``dynamic`` with ``formation_aids``."""

_BASELINES: tuple[tuple[str, str, tuple[tuple[str, Any], ...]], ...] = (
    ("fixed", "fixed", ()),
    ("dynamic", "dynamic", ()),
    (AIDED, "dynamic", (("formation_aids", True),)),
)
"""The heterogeneous experiment's baselines: label, policy, policy parameters."""


def _course_baselines() -> tuple[tuple[str, str, tuple[tuple[str, Any], ...]], ...]:
    """The courses experiment's baselines: every policy of COURSE_POLICIES, then the aided one."""
    return (*((p, p, ()) for p in COURSE_POLICIES), _BASELINES[-1])


def _courses(n: int, seed: int) -> list[Trial]:
    return [
        Trial(
            f"{course}/{baseline}/{threshold}",
            policy,
            "aibo-diamond",
            course,
            seed + k,
            big_loss=threshold,
            noise="blob-bursts",
            message_loss=0.1,
            policy_params=(*ADOPTION, *params),
            focus="Shayke",
            labels=(("baseline", baseline),),
        )
        for course in ("turns", "obstacles")
        for threshold in THRESHOLDS
        for baseline, policy, params in _course_baselines()
        for k in range(n)
    ]


HETEROGENEOUS_COURSES: tuple[str, ...] = ("straight-6m", "turns")
"""Courses the heterogeneous teams drive."""


def _heterogeneous(n: int, seed: int) -> list[Trial]:
    out = []
    for name in HETEROGENEOUS_PRESETS:
        formation, team = name.rsplit("-", 1)
        for course in HETEROGENEOUS_COURSES:
            for baseline, policy, params in _BASELINES:
                out += [
                    Trial(
                        f"{name}/{course}/{baseline}",
                        policy,
                        name,
                        course,
                        seed + k,
                        policy_params=params,
                        labels=(("formation", formation), ("team", team), ("baseline", baseline)),
                    )
                    for k in range(n)
                ]
    return out


DIAGNOSIS_CONDITIONS: tuple[tuple[str, str], ...] = (
    ("aibo-diamond", "none"),
    ("aibo-diamond", "stuck-pan:Shayke:60"),
    ("aibo-diamond", "stuck-pan:Shayke:30@1"),
    ("aibo-diamond", "colour-blind:Shayke:orange@1"),
    ("square-8", "colour-blind:r3:pink@1"),
)
"""``(scenario, fault)`` of the diagnosis experiment (``none``: no fault). On the
diamond Shayke's targets lie at -20, +10 and -50 degrees: stuck at 60 degrees
none is in view, at 30 degrees from 1 s only Ubu; Gavri, its first target,
carries orange. On the square r3 can follow r1 and r7, both pink, so the
colour is ruled out only after losses of both."""


def _diagnosis(n: int, seed: int) -> list[Trial]:
    return [
        Trial(
            f"{scenario}/{fault}/{policy}",
            policy,
            scenario,
            "straight-6m",
            seed + k,
            faults=() if fault == "none" else (fault,),
            noise="blob-bursts",
            policy_params=ADOPTION,
            labels=(("fault", fault),),
        )
        for scenario, fault in DIAGNOSIS_CONDITIONS
        for policy in ("dynamic", "dynamic-diagnose")
        for k in range(n)
    ]


EXPERIMENTS: dict[str, Experiment] = {
    "fixed": Experiment(
        "fixed",
        "Fixed control graphs (thesis Section 5.1)",
        "The AIBO triangle and diamond on the straight 6 m course under fixed control graphs "
        "that differ only in Shayke's target, forced by Shayke's pan table "
        "(`formation_env.evaluation.variants`). Robots wait for a lost target (the `static` "
        "protocol, big loss 11 frames, little loss 4) as the AIBOs did. Noise `blob-bursts`.",
        _fixed,
        ("formation", "shayke_target"),
        "shayke_target",
        strata=("formation",),
        bars=FIXED_BARS,
        expectations=FIXED_FINDINGS,
        formations=tuple(
            FormationPlot(
                f"fig5_6_{f}_average_formation",
                f"aibo-{f}",
                f"Average {f} per control graph (Fig. 5.6)",
                ("shayke_target",),
                where=(("formation", f),),
                robots=("Gavri", "Ubu", "Shayke", "Poli") if f == "diamond" else (),
            )
            for f in ("triangle", "diamond")
        ),
    ),
    "switching": Experiment(
        "switching",
        "Dynamic switching (thesis Section 5.2)",
        "The AIBO diamond on the straight 6 m course, leader at a fixed speed, `static` "
        "(the same graph regenerated after every big loss) against `dynamic` (the thesis's "
        "switching protocol), big-loss threshold 4, 20 and 40 frames (one frame = one step "
        "= 0.1 s). Noise `blob-bursts` makes Shayke lose the leader as the AIBOs did.",
        _switching,
        ("policy", "big_loss"),
        "policy",
        strata=("big_loss",),
        bars=SWITCHING_BARS,
        expectations=SWITCHING_FINDINGS,
        formations=(
            FormationPlot(
                "fig5_10_average_formation",
                "aibo-diamond",
                "Average diamond, static vs dynamic (Fig. 5.10)",
                ("policy",),
                panels="big_loss",
                robots=("Gavri", "Ubu", "Shayke", "Poli"),
            ),
        ),
    ),
    "courses": Experiment(
        "courses",
        "Switching on courses with turns and obstacles (beyond the thesis)",
        "The `switching` comparison on the `turns` and `obstacles` courses, with the "
        "acknowledged (`dynamic-ack`) and coordinator (`centralized`) protocols added and "
        "10% of messages lost per receiver, so the protocols' differences show, and `dynamic` "
        "with the scripted baseline's formation aids and collision avoidance "
        "(`dynamic + aids`: `formation_aids=true`).",
        _courses,
        ("course", "baseline", "big_loss"),
        "baseline",
        strata=("course", "big_loss"),
        bars=tuple(
            Bar(
                f"{course}_{metric}",
                metric,
                f"{title}, {course}",
                unit,
                "big_loss",
                (("course", course),),
            )
            for course in ("turns", "obstacles")
            for metric, title, unit in (
                ("connected_pct", "Time connected", "%"),
                ("course_time_s", "Time to complete the course", "s"),
                ("formation_pct_both", "Formation kept (both)", "% of follower-steps"),
                ("disagreements", "Switches that left robots disagreeing", "count"),
            )
        ),
        expectations=COURSE_FINDINGS,
    ),
    "heterogeneous": Experiment(
        "heterogeneous",
        "Heterogeneous teams (thesis Section 5.3)",
        "The control graphs of the 7-, 8- and 9-robot teams of Figures 5.16-5.18, drawn and "
        "tabulated, and each team driven along the straight 6 m course and the `turns` course "
        "with its fixed optimal graph, with dynamic switching, and with dynamic switching and "
        "the scripted baseline's formation aids and collision avoidance (`dynamic + aids`: "
        "`formation_aids=true`; default detection noise). The thesis drew these graphs without "
        "driving them; the driving is beyond it.",
        _heterogeneous,
        ("scenario", "course", "baseline"),
        "baseline",
        strata=("scenario", "course"),
        bars=tuple(
            Bar(
                f"{metric}_{course}",
                metric,
                f"{title} per team, {course}",
                unit,
                "scenario",
                (("course", course),),
            )
            for course in HETEROGENEOUS_COURSES
            for metric, title, unit in (
                ("position_error_mm", "Position error", "mm"),
                ("connected_pct", "Time connected", "%"),
                ("formation_pct_both", "Formation kept (both)", "% of follower-steps"),
            )
        ),
        expectations=(
            Expectation(
                "connected_pct",
                "fixed",
                "dynamic",
                "higher",
                "switching keeps a heterogeneous team connected longer (beyond the thesis)",
                significant=False,
            ),
            Expectation(
                "formation_pct_both",
                "dynamic",
                AIDED,
                "higher",
                "the formation aids keep a heterogeneous team in formation longer "
                "(beyond the thesis)",
                significant=False,
            ),
        ),
        graphs=HETEROGENEOUS_PRESETS,
    ),
    "diagnosis": Experiment(
        "diagnosis",
        "Failure diagnosis (beyond the thesis: its Chapter 6)",
        "`dynamic` against `dynamic-diagnose`, which, when a robot's losses show a cause, "
        "marks every target that cause rules out as impossible to monitor: a pan that does "
        "not follow its command rules out the targets outside the stuck field of view, and "
        "losing every target of one colour rules out that colour for the sensor. One fault "
        "per condition (or none), the diamond and the 8-robot square on the straight 6 m "
        "course, `blob-bursts` noise, the protocol's `adoption` on.",
        _diagnosis,
        ("scenario", "fault", "policy"),
        "policy",
        strata=("scenario", "fault"),
        bars=tuple(
            Bar(f"diagnosis_{metric}", metric, title, unit, "fault")
            for metric, title, unit in (
                ("switches", "Target switches", "count"),
                ("connected_pct", "Time connected", "%"),
                ("course_time_s", "Time to complete the course", "s"),
            )
        ),
        expectations=DIAGNOSIS_FINDINGS,
    ),
}
"""Every experiment by name, in the order ``all`` runs them."""


def experiment(name: str) -> Experiment:
    """The experiment called ``name``.

    Raises:
        ScenarioError: No such experiment (field ``experiment``).
    """
    if name not in EXPERIMENTS:
        raise ScenarioError(
            "experiment", f"expected one of {', '.join(EXPERIMENTS)} or all, got {name!r}"
        )
    return EXPERIMENTS[name]
