"""Failure diagnosis: ``dynamic-diagnose`` against ``dynamic`` under faults.

Run as ``.venv/bin/python benchmarks/bench_diagnosis.py [--seeds 10]``.

The conditions of the ``diagnosis`` experiment
(``formation-env evaluate --experiment diagnosis``; ``straight-6m``,
``blob-bursts`` noise, the protocol's ``adoption`` on), one fault per
condition, the same seeds for both policies; on ``aibo-diamond``:

* ``none``: no fault (what diagnosis costs when nothing is broken: noise
  losses may look like a colour the robot cannot see);
* ``stuck-pan:Shayke:60``: Shayke's head stuck at 60 degrees from the start:
  none of its three targets (at -20, +10 and -50 degrees) is in view there;
* ``stuck-pan:Shayke:30@1``: stuck at 30 degrees from 1 s: only Ubu (+10)
  stays in view;
* ``colour-blind:Shayke:orange@1``: from 1 s Shayke's head misses orange,
  the marker of Gavri, its first target;

and on ``square-8`` (eight robots: the palette's colours come round again),
``colour-blind:r3:pink@1``: r3 follows the leader r1 and can also follow r7,
both pink, so the colour is ruled out only after losses of both.

Per condition and metric (switches, time connected %, course time s) the
table gives each policy's mean, the Welch difference ``diagnose - dynamic``
with its 95% interval, and the Welch p-value Holm-adjusted over the table.
"""

from __future__ import annotations

import argparse

from formation_env.baselines.batch import run_scripted_batch
from formation_env.evaluation.experiments import DIAGNOSIS_CONDITIONS
from formation_env.evaluation.stats import holm, mean_difference, welch
from formation_env.world.noise import noise_model

CONDITIONS = DIAGNOSIS_CONDITIONS
POLICIES = ("dynamic", "dynamic-diagnose")
METRICS = (
    ("switches", "switches"),
    ("connected_pct", "connected %"),
    ("course_time_s", "course s"),
)


def main() -> None:
    """Run every condition and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=10)
    seeds = list(range(parser.parse_args().seeds))
    rows = []
    for scenario, fault in CONDITIONS:
        values = {}
        for policy in POLICIES:
            results = run_scripted_batch(
                policy,
                scenario,
                "straight-6m",
                seeds,
                faults=() if fault == "none" else (fault,),
                detection=noise_model("blob-bursts"),
                policy_params={"adoption": True},
            )
            values[policy] = {key: [r.metrics[key] for r in results] for key, _ in METRICS}
        for key, label in METRICS:
            a, b = values["dynamic"][key], values["dynamic-diagnose"][key]
            rows.append((f"{scenario} {fault}", label, a, b, mean_difference(a, b), welch(a, b)))
    adjusted = holm(row[5] for row in rows)
    print("| condition | metric | dynamic | diagnose | diff [95% CI] | p (Holm) |")
    print("|---|---|---|---|---|---|")
    for (fault, label, a, b, (d, low, high), _), p in zip(rows, adjusted, strict=True):
        print(
            f"| {fault} | {label} | {sum(a) / len(a):.1f} | {sum(b) / len(b):.1f} "
            f"| {d:+.1f} [{low:+.1f}, {high:+.1f}] | {p:.3g} |"
        )


if __name__ == "__main__":
    main()
