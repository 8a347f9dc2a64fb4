"""The control-graph part of a report: each team's graph, Table 3.2's comparison, Section 5.3."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

__all__ = ["graphs_section", "social_section"]


def graphs_section(names: Sequence[str], folder: Path, draw: bool) -> str:
    """Write the control graphs of the presets ``names`` into ``folder``; return their section.

    Each team's graph as JSON and (with ``draw``) PNG, a table of its edges, Table 3.2's
    social-against-individual comparison, and whether the sensors change the graphs.
    """
    from formation_env.evaluation.report import markdown_table
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.export import format_exact
    from formation_env.graphs.gallery import write_preset_graphs
    from formation_env.graphs.multigraph import monitoring_multigraph
    from formation_env.presets import preset

    write_preset_graphs(folder, names, draw=draw)
    lines = ["## Control graphs", ""]
    targets: dict[str, dict[str, tuple[str, ...]]] = {}
    for name in names:
        graph = control_graph(monitoring_multigraph(preset(name)))
        rows = [
            [
                e.follower,
                e.target,
                e.sensor,
                format_exact(e.weight),
                format_exact(e.path_cost),
                e.hops,
            ]
            for e in graph.edges()
        ]
        parts = name.split("-")  # "stairs-9-type4-printed": formation stairs-9
        formation, team = "-".join(parts[:2]), "-".join(parts[2:])
        targets.setdefault(formation, {})[team] = tuple(str(r[1]) for r in rows)
        lines += [f"### {name} (leader {graph.leader_name})", ""]
        if draw:
            lines += [f"![{name}](graphs/{name}.png)", ""]
        header = ["follower", "target", "sensor", "weight", "path cost", "hops"]
        lines += [markdown_table(header, rows), ""]
    lines += social_section(names)
    lines += ["### Do sensors change the monitoring rules? (Section 5.3)", ""]
    for formation, teams in targets.items():
        distinct = len(set(teams.values()))
        verdict = "agrees" if distinct > 1 else "does not show it"
        lines.append(
            f"- {formation}: {len(teams)} teams ({', '.join(teams)}), {distinct} different "
            f"target assignments: **{verdict}** (thesis: sensor configurations significantly "
            "affect the monitoring rules)."
        )
    return "\n".join(lines) + "\n"


def social_section(names: Sequence[str]) -> list[str]:
    """Table 3.2's comparison, socially against individually optimal graphs, for each team.

    The thesis compares them on the multi-graph of its Figure 3.2, which it
    does not print, so that table cannot be re-run; the same comparison is
    made here on every team's own multi-graph.
    """
    from formation_env.evaluation.report import markdown_table
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.export import format_exact
    from formation_env.graphs.multigraph import monitoring_multigraph
    from formation_env.presets import preset

    rows = []
    for name in names:
        mg = monitoring_multigraph(preset(name))
        social, individual = control_graph(mg, None, "social"), control_graph(mg)
        rows.append(
            [
                name,
                *(format_exact(g.edge_weight_sum) for g in (social, individual)),
                *(format_exact(g.path_cost_sum) for g in (social, individual)),
                "yes" if social.target != individual.target else "no",
            ]
        )
    header = [
        "team",
        "social cost: social graph",
        "social cost: individual graph",
        "individual cost: social graph",
        "individual cost: individual graph",
        "graphs differ",
    ]
    return [
        "### Socially against individually optimal graphs (Table 3.2)",
        "",
        "The thesis compares them on the multi-graph of its Figure 3.2, whose edges and "
        "weights it does not print, so Table 3.2 itself cannot be re-run; the test suite "
        "checks the comparison on constructed multi-graphs. Here it is made on each "
        "team: the social cost is the sum of the chosen edges' weights, the individual "
        "cost the sum of the followers' path costs to the leader.",
        "",
        markdown_table(header, rows),
        "",
    ]
