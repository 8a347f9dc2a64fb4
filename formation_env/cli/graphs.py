"""The graph subcommands: ``graph``, ``allocate``, ``presets``, ``show``, ``draw`` and ``demo``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from formation_env.cli.common import json_text, table
from formation_env.errors import ScenarioError
from formation_env.files import check_output, new_directory, new_file
from formation_env.graphs.export import EDGE_COLUMNS, edge_rows, format_exact
from formation_env.scenario_io import resolve_scenario

__all__ = ["add_graph_commands"]

_SCENARIO_HELP = "scenario file (YAML/JSON) or preset name"


def _graph(args: argparse.Namespace) -> int:
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.export import control_graph_to_json
    from formation_env.graphs.multigraph import monitoring_multigraph

    scenario = resolve_scenario(args.scenario)
    objective = args.objective or scenario.objective
    mg = monitoring_multigraph(scenario)
    graph = control_graph(mg, args.leader, objective)
    if args.json:
        print(json_text(control_graph_to_json(graph)))
        return 0
    unit = scenario.length_unit
    chosen = "given" if (args.leader or scenario.leader) else "selected"
    print(
        f"{scenario.name}: leader {graph.leader_name} ({chosen}), objective {objective}, "
        f"total cost {format_exact(graph.total_cost)}"
    )
    print()
    rows = [
        [*row, f"{e.separation:.2f}", f"{e.bearing:.2f}"]
        for row, e in zip(edge_rows(graph), graph.edges(), strict=True)
    ]
    print(table(rows, [*EDGE_COLUMNS, f"separation ({unit})", "bearing (deg)"]))
    print()
    print(f"monitoring multi-graph: {mg.num_edges} edges")
    edges = [[e.source, e.target, e.sensor, format_exact(e.weight)] for e in mg.edges()]
    print(table(edges, ["source", "target", "sensor", "weight"]))
    return 0


def _allocate(args: argparse.Namespace) -> int:
    from formation_env.graphs.allocation import allocate

    scenario = resolve_scenario(args.scenario)
    result = allocate(scenario, leader=args.leader)
    if args.json:
        print(json_text(result.to_json()))
        return 0
    chosen = "given" if (args.leader or scenario.leader) else "selected"
    search = "exact" if result.exact else "local search, not proven best"
    print(
        f"{scenario.name}: leader {result.leader} ({chosen}), "
        f"total cost {format_exact(result.total_cost)}, total hops {result.total_hops} ({search})"
    )
    print()
    rows = [
        [robot.name, robot.type, str(place), *(str(v) for v in robot.position), edge]
        for robot, place, edge in zip(
            result.scenario.robots,
            result.places.values(),
            _edge_texts(result.control_graph),
            strict=True,
        )
    ]
    unit = scenario.length_unit
    print(table(rows, ["robot", "type", "place", f"x ({unit})", f"y ({unit})", "follows"]))
    return 0


def _edge_texts(graph: Any) -> list[str]:
    """Per robot, ``target with sensor, path cost C, H hops``, or ``(leader)``."""
    texts = ["(leader)"] * len(graph.target)
    names = graph.multigraph.names
    for e in graph.edges():
        texts[names.index(e.follower)] = (
            f"{e.target} with {e.sensor}, path cost {format_exact(e.path_cost)}, hops {e.hops}"
        )
    return texts


def _presets(args: argparse.Namespace) -> int:
    from formation_env.presets import ROBOT_TYPES, describe, preset_names

    names = preset_names()
    width = max(len(n) for n in names)
    for name in names:
        print(f"{name.ljust(width)}  {describe(name)}")
    print()
    print(f"robot types: {', '.join(ROBOT_TYPES)}")
    print("(formation-env show NAME prints a preset as a scenario file, a robot type as in")
    print("a scenario's robot_types)")
    return 0


def _robot_type_yaml(name: str) -> str:
    """The YAML of the preset robot type ``name``: ``{name: {radius, sensors}}``."""
    import yaml

    from formation_env.presets import line
    from formation_env.scenario_io import scenario_to_dict

    types: dict[str, Any] = scenario_to_dict(line(1, 10_000, name))["robot_types"]
    return yaml.safe_dump(types, sort_keys=False, default_flow_style=None, width=100)


def _show(args: argparse.Namespace) -> int:
    from formation_env.presets import ROBOT_TYPES, preset
    from formation_env.scenario_io import scenario_to_yaml

    if args.name in ROBOT_TYPES:
        sys.stdout.write(_robot_type_yaml(args.name))
        return 0
    try:
        scenario = preset(args.name)
    except ScenarioError as error:
        raise ScenarioError("", f"{error}; robot types are {', '.join(ROBOT_TYPES)}") from None
    sys.stdout.write(scenario_to_yaml(scenario))
    return 0


def _draw(args: argparse.Namespace) -> int:
    from formation_env.graphs.control import control_graph
    from formation_env.graphs.drawing import DRAWING_FORMATS, save_drawing
    from formation_env.graphs.multigraph import monitoring_multigraph

    output = Path(args.output)
    if output.suffix.lower().lstrip(".") not in DRAWING_FORMATS:
        raise ScenarioError(
            "--output", f"expected a .png, .pdf or .svg file name, got {args.output!r}"
        )
    check_output(output, "--output", directory=False)
    scenario = resolve_scenario(args.scenario)
    graph = control_graph(
        monitoring_multigraph(scenario), args.leader, args.objective or scenario.objective
    )
    with new_file(output, "--output") as temp:
        save_drawing(graph, temp, coverage=args.coverage, multigraph_edges=args.multigraph)
    print(f"wrote {output}")
    return 0


def _demo(args: argparse.Namespace) -> int:
    from formation_env.graphs.gallery import write_preset_graphs

    out = Path(args.out) / "graphs"
    with new_directory(out, "--out") as work:
        write_preset_graphs(work, draw=not args.no_draw)
    print(f"wrote the control graphs of the thesis presets to {out}/ (see {out / 'index.md'})")
    return 0


def add_graph_commands(sub: Any) -> None:
    """Add ``graph``, ``allocate``, ``presets``, ``show``, ``draw`` and ``demo`` to ``sub``."""
    graph = sub.add_parser("graph", help="compute the control graph of a scenario or preset")
    graph.add_argument("scenario", help=_SCENARIO_HELP)
    graph.add_argument("--leader", help="leader name (default: the scenario's, else selected)")
    graph.add_argument(
        "--objective",
        choices=["individual", "social"],
        help="cost to minimise (default: the scenario's)",
    )
    graph.add_argument(
        "--json", action="store_true", help="print the JSON object of the format document"
    )
    graph.set_defaults(func=_graph)

    allocate = sub.add_parser(
        "allocate", help="put the robots on the places of a scenario at the least control cost"
    )
    allocate.add_argument("scenario", help=_SCENARIO_HELP)
    allocate.add_argument(
        "--leader", help="name of the robot that must lead (default: the scenario's, else selected)"
    )
    allocate.add_argument(
        "--json", action="store_true", help="print the JSON object of the format document"
    )
    allocate.set_defaults(func=_allocate)

    presets = sub.add_parser("presets", help="list the presets and the robot types")
    presets.set_defaults(func=_presets)

    show = sub.add_parser("show", help="print a preset or a robot type as YAML")
    show.add_argument("name", help="preset name or robot type name (see presets)")
    show.set_defaults(func=_show)

    draw = sub.add_parser("draw", help="draw the control graph to an image (PNG, PDF or SVG)")
    draw.add_argument("scenario", help=_SCENARIO_HELP)
    draw.add_argument(
        "-o",
        "--output",
        required=True,
        help="image file (.png, .pdf or .svg; missing directories are created)",
    )
    draw.add_argument("--leader", help="leader name (default: the scenario's, else selected)")
    draw.add_argument(
        "--objective",
        choices=["individual", "social"],
        help="cost to minimise (default: the scenario's)",
    )
    draw.add_argument("--coverage", action="store_true", help="draw the sensors' coverage wedges")
    draw.add_argument("--multigraph", action="store_true", help="draw the multi-graph underneath")
    draw.set_defaults(func=_draw)

    demo = sub.add_parser("demo", help="write the control graphs of every thesis preset")
    demo.add_argument("--out", default="results", help="output directory (OUT/graphs/ is replaced)")
    demo.add_argument("--no-draw", action="store_true", help="JSON and index only, no drawings")
    demo.set_defaults(func=_demo)
