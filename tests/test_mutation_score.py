"""The mutation-score table groups mutmut's mutants by module."""

from __future__ import annotations

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / ".ci" / "mutation_score.py"


def _module():  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location("mutation_score", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_tally_groups_functions_and_methods_by_module() -> None:
    lines = [
        "    formation_env.graphs.labels.x_label__mutmut_1: killed",
        "    formation_env.graphs.labels.x_label__mutmut_2: survived",
        "    formation_env.graphs.labels.xǁTableǁapply__mutmut_3: timeout",
        "    formation_env.envs.metrics.x_step_infos__mutmut_1: no tests",
        "not a mutant line",
    ]
    counts = _module().tally(lines)
    assert set(counts) == {"formation_env.graphs.labels", "formation_env.envs.metrics"}
    labels = counts["formation_env.graphs.labels"]
    assert (labels["killed"], labels["survived"], labels["timeout"]) == (1, 1, 1)
    assert counts["formation_env.envs.metrics"]["no tests"] == 1
