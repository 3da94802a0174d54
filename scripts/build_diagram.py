#!/usr/bin/env python3
"""Builds the quadruped diagram of a scenario and prints its systems and
ports; optionally writes the system graph (Graphviz) as DOT text or a PNG.

    python scripts/build_diagram.py [--scenario flat_trot]
        [--scenario-text '{cpg: {gait: walk}}'] [--no-loggers]
        [--dot FILE.dot] [--png FILE.png] [--max-depth 1]

For every system of ``cpg_drake.simulation.diagram.MakeQuadrupedDiagram``'s diagram it
prints the system's name and class, then each input port with the output
port that feeds it and each output port with its size (``abstract`` for
non-vector ports). ``--png`` renders the graph with pydot, which needs
Graphviz's ``dot`` program (e.g. ``apt-get install graphviz``); ``--dot``
writes the text that Drake's ``GetGraphvizString`` returns and needs
nothing else. The exit status is 0 on success, 1 if the PNG could not be
rendered and 2 for bad input (e.g. an unknown scenario).
"""

import argparse
import sys
from pathlib import Path

from pydrake.systems.framework import PortDataType

from cpg_drake.simulation.diagram import MakeQuadrupedDiagram
from cpg_drake.simulation.scenarios import LoadScenario
from cpg_drake.viz.system_graph import RenderDot


def PortSize(port) -> str:
    """A port's size as text: its vector size, or "abstract"."""
    if port.get_data_type() == PortDataType.kVectorValued:
        return str(port.size())
    return "abstract"


def DescribeDiagram(diagram, skip_loggers: bool = False) -> list:
    """One line per system and per port of ``diagram``'s direct children.

    Input ports show the output port connected to them ("<- system.port"),
    or "(unconnected)".
    """
    sources = {}
    for (system, index), (src, src_index) in \
            diagram.connection_map().items():
        port = src.get_output_port(src_index)
        sources[(system.get_name(), int(index))] = \
            f"{src.get_name()}.{port.get_name()}"
    lines = []
    for system in diagram.GetSystems():
        kind = type(system).__name__
        if skip_loggers and kind == "VectorLogSink":
            continue
        lines.append(f"{system.get_name()} ({kind})")
        for i in range(system.num_input_ports()):
            port = system.get_input_port(i)
            source = sources.get((system.get_name(), i), "(unconnected)")
            if source != "(unconnected)":
                source = f"<- {source}"
            lines.append(f"    in  {port.get_name()} [{PortSize(port)}] "
                         f"{source}")
        for i in range(system.num_output_ports()):
            port = system.get_output_port(i)
            lines.append(f"    out {port.get_name()} [{PortSize(port)}]")
    return lines


def RenderPng(dot_text: str, path) -> None:
    """Renders Graphviz text to a PNG file, left to right
    (``cpg_drake.viz.system_graph.RenderDot``).

    Raises:
        RuntimeError: pydot or Graphviz's ``dot`` program is missing, or
            the rendering failed.
    """
    RenderDot(dot_text, path, "png", rankdir="LR")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scenario", default="flat_trot",
                        help="a named scenario of models/scenarios.yaml "
                             "(default flat_trot)")
    parser.add_argument("--scenario-text", default="{}",
                        help="YAML applied on top, e.g. "
                             "'{terrain: {kind: rock_bars}}'")
    parser.add_argument("--no-loggers", action="store_true",
                        help="leave the VectorLogSinks out of the listing")
    parser.add_argument("--dot", metavar="FILE",
                        help="write the Graphviz text of the diagram here")
    parser.add_argument("--png", metavar="FILE",
                        help="render the system graph to this PNG (needs "
                             "Graphviz's dot)")
    parser.add_argument("--max-depth", type=int, default=1,
                        help="depth of the graph (1: the diagram's "
                             "systems, not their insides)")
    args = parser.parse_args(argv)
    try:
        scenario = LoadScenario(None, args.scenario, args.scenario_text)
    except ValueError as e:
        print(f"build_diagram: error: {e}", file=sys.stderr)
        return 2
    built = MakeQuadrupedDiagram(scenario)
    diagram = built.diagram
    systems = diagram.GetSystems()
    print(f"diagram '{diagram.get_name()}' for scenario '{args.scenario}' "
          f"({scenario.description}): {len(systems)} systems, "
          f"{len(diagram.connection_map())} connections")
    for line in DescribeDiagram(diagram, args.no_loggers):
        print(line)
    if args.dot or args.png:
        dot_text = diagram.GetGraphvizString(max_depth=args.max_depth)
        if args.dot:
            Path(args.dot).parent.mkdir(parents=True, exist_ok=True)
            Path(args.dot).write_text(dot_text)
            print(f"wrote {args.dot}")
        if args.png:
            try:
                RenderPng(dot_text, args.png)
            except RuntimeError as e:
                print(f"build_diagram: {e}", file=sys.stderr)
                return 1
            print(f"wrote {args.png}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
