"""Control graphs of every thesis preset, written as JSON, drawings and an index.

This is what ``make demo`` runs until the evaluation exists: for each preset,
``<preset>.json`` (the object of ``formation-env graph --json``, individual and
social), ``<preset>.png`` (drawn as the thesis's Figures 5.16-5.18) and one
``index.md`` that tabulates leaders and costs (as Table 3.2 compares them).
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

from formation_env.files import replaced_file
from formation_env.graphs.control import control_graph
from formation_env.graphs.export import control_graph_to_json, format_exact
from formation_env.graphs.multigraph import monitoring_multigraph
from formation_env.presets import FIXED_PRESETS, describe, preset

__all__ = ["write_preset_graphs"]


def _write_text(path: Path, text: str) -> None:
    with replaced_file(path) as temp:
        temp.write_text(text, encoding="utf-8")


def write_preset_graphs(
    out: str | Path, names: Iterable[str] | None = None, *, draw: bool = True
) -> Path:
    """Write the control graphs of presets to ``out`` and return the index file.

    Args:
        out: Output directory (created if missing).
        names: Preset names (default: every fixed preset).
        draw: Whether to draw PNGs (needs matplotlib, the ``viz`` extra).
    """
    folder = Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    rows = []
    for name in list(names) if names is not None else list(FIXED_PRESETS):
        mg = monitoring_multigraph(preset(name))
        individual = control_graph(mg)
        social = control_graph(mg, None, "social")
        data = {
            "preset": name,
            "description": describe(name),
            "individual": control_graph_to_json(individual),
            "social": control_graph_to_json(social),
        }
        _write_text(folder / f"{name}.json", json.dumps(data, indent=1) + "\n")
        if draw:
            from formation_env.graphs.drawing import save_drawing

            save_drawing(individual, folder / f"{name}.png", coverage=len(mg.names) <= 4)
        rows.append(
            f"| {name} | {len(mg.names)} | {mg.num_edges} | {individual.leader_name} "
            f"| {format_exact(individual.path_cost_sum)} "
            f"| {format_exact(individual.edge_weight_sum)} "
            f"| {social.leader_name} | {format_exact(social.path_cost_sum)} "
            f"| {format_exact(social.edge_weight_sum)} |"
            + (f" ![{name}]({name}.png) |" if draw else " |")
        )
    index = folder / "index.md"
    lines = [
        "# Control graphs of the thesis presets",
        "",
        "Individual: the modified Dijkstra of thesis Algorithm 3 with leader selection",
        "(Algorithm 5); social: the minimum-cost arborescence. For each, the sum of the",
        "followers' path costs (individual cost) and of the chosen edges' weights",
        "(social cost), as Table 3.2 compares them. Per-preset JSON beside this file.",
        "",
        "| preset | robots | multi-graph edges | leader | individual cost | social cost "
        "| social leader | its individual cost | its social cost | drawing |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
    ]
    _write_text(index, "\n".join(lines))
    return index
