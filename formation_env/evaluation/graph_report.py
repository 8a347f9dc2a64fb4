"""The control-graph part of a report: each team's graph, Table 3.2's comparison, Section 5.3."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

__all__ = ["graphs_section", "skipping_followers", "social_section"]


def graphs_section(names: Sequence[str], folder: Path, draw: bool) -> str:
    """Write the control graphs of the presets ``names`` into ``folder``; return their section.

    Each team's graph as JSON and (with ``draw``) PNG, a table of its edges, Table 3.2's
    social-against-individual comparison, and whether the sensors change the graphs.
    """
    from formation_env.evaluation.report import markdown_table
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.export import EDGE_COLUMNS, edge_rows
    from formation_env.graphs.gallery import write_preset_graphs
    from formation_env.graphs.multigraph import monitoring_multigraph
    from formation_env.presets import preset

    write_preset_graphs(folder, names, draw=draw)
    lines = ["## Control graphs", ""]
    targets: dict[str, dict[str, tuple[str, ...]]] = {}
    for name in names:
        graph = control_graph(monitoring_multigraph(preset(name)))
        rows = edge_rows(graph)
        parts = name.split("-")  # "stairs-9-type4-printed": formation stairs-9
        formation, team = "-".join(parts[:2]), "-".join(parts[2:])
        targets.setdefault(formation, {})[team] = tuple(str(r[1]) for r in rows)
        lines += [f"### {name} (leader {graph.leader_name})", ""]
        if draw:
            lines += [f"![{name}](graphs/{name}.png)", ""]
        lines += [markdown_table(EDGE_COLUMNS, rows), ""]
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
    if "triangle-7-type4" in names:
        lines.append(_skip_finding("triangle-7-type4"))
    return "\n".join(lines) + "\n"


def skipping_followers(name: str) -> list[tuple[str, str, str]]:
    """Followers of preset ``name`` that monitor a robot nearer the leader over a closer one.

    ``(follower, its target, the closer robot it could monitor)`` where the target is
    farther from the follower than some robot the follower has an edge to, and that
    closer robot has more hops to the leader: Fig. 5.16-b's pattern.
    """
    import math

    from formation_env.graphs.control import control_graph
    from formation_env.graphs.multigraph import monitoring_multigraph
    from formation_env.presets import preset

    scenario = preset(name)
    mg = monitoring_multigraph(scenario)
    graph = control_graph(mg)
    xy = [(float(r.position[0]), float(r.position[1])) for r in scenario.robots]
    names = scenario.names
    out = []
    for v, u in enumerate(graph.target):
        if u is None:
            continue
        seen = {int(mg.target[e]) for e in range(mg.num_edges) if int(mg.source[e]) == v}
        for w in seen - {u}:
            hops_w, hops_u = graph.hops[w], graph.hops[u]
            closer = math.dist(xy[v], xy[w]) < math.dist(xy[v], xy[u])
            if closer and hops_w is not None and hops_u is not None and hops_w > hops_u:
                out.append((names[v], names[u], names[w]))
    return out


def _skip_finding(name: str) -> str:
    found = skipping_followers(name)
    verdict = "agrees" if found else "does not show it"
    where = "; ".join(f"{v} monitors {u}, not the closer {w}" for v, u, w in found) or "none"
    return (
        f"- Fig. 5.16-b, {name}: a trailing robot monitors a robot farther from it but nearer "
        f"the leader, rather than a closer one further removed ({where}): **{verdict}** "
        "(a reconstruction of the formation; the thesis prints no coordinates)."
    )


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
