"""The README's Python tour runs as written."""

from __future__ import annotations

import re
from pathlib import Path


def test_readme_python_tour_runs(tmp_path, monkeypatch):
    text = (Path(__file__).parents[1] / "README.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks
    monkeypatch.chdir(tmp_path)
    namespace: dict[str, object] = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert (tmp_path / "diamond.png").exists()
    new = namespace["new"]
    assert new.legal and new.multigraph.names[new.target[3]] == "Ubu"
    # The scripted-baseline tour: Shayke's stuck head leaves it Ubu only.
    assert namespace["env"].assignment["Shayke"] == ("Ubu", "head")
    assert namespace["result"].metrics["switches"] >= 1
    # The evaluation tour writes a report.
    assert namespace["reports"]["switching"].read_text().startswith("# Dynamic switching")
    assert (tmp_path / "results" / "switching" / "summary.json").exists()
    # The learned-reassignment tour takes one legal decision.
    assert namespace["info"]["decisions"] == 1
