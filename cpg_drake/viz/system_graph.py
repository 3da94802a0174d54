"""A readable picture of the quadruped diagram: its systems (without the
loggers and the plumbing) grouped by the paper's parts, and the signals
between them, as Graphviz DOT text.

Drake's own ``diagram.GetGraphvizString()`` draws every system and port; on
the ~45 systems of the walking diagram that is a picture a few thousand
pixels wide. This one keeps the architecture: what talks to what.
"""

from __future__ import annotations

from pydrake.systems.framework import PortDataType

# Group of each system, by name (first match of a prefix), in drawing order.
_GROUPS = (
    ("commands and supervision (beyond the paper)",
     ("commands", "supervisor")),
    ("CPG (§II, §III-A)", ("cpg_commander", "cpg_")),
    ("plant", ("plant", "pushes")),
    ("sensor group (Fig. 4)", ("body_state_sensor", "foot_contact_sensor",
                              "body_acceleration")),
    ("central controller (Fig. 5, §III-B..E)",
     ("state_analysis", "rpy_balance", "collision", "body_balance",
      "reflex_sum")),
    ("monitors", ("fall_detector",)),
)
# Pass-through systems drawn as edges: their name -> shown as.
_PLUMBING = ("cpg_desired_states", "cpg_joint_command",
             "command_to_actuator_order", "reflex_per_joint_type")


def _Group(name):
    if name in _PLUMBING:
        return None
    for label, prefixes in _GROUPS:
        if any(name == p or name.startswith(p) for p in prefixes):
            return label
    return None


# The four CPG units are drawn as one node.
_UNITS = tuple(f"cpg_{joint}" for joint in ("hip_roll", "hip_pitch",
                                            "knee", "ankle"))
_UNITS_NODE = "cpg_{hip_roll, hip_pitch, knee, ankle}"


def _Node(name):
    return _UNITS_NODE if name in _UNITS else name


def ArchitectureDot(diagram) -> str:
    """DOT text of ``diagram``'s systems by group and their connections
    (loggers left out; multiplexers and gains between two systems drawn as
    one edge, labelled with the source's output port; the four CPG units
    as one node)."""
    systems = {s.get_name(): s for s in diagram.GetSystems()}
    shown = {n for n in systems if _Group(n) is not None}
    edges = {}

    def Sources(system_name, port_index, seen=()):
        """The shown systems feeding an input port, through plumbing."""
        out = []
        for (dst, dst_index), (src, src_index) in \
                diagram.connection_map().items():
            if dst.get_name() != system_name or int(dst_index) != port_index:
                continue
            src_name = src.get_name()
            port = src.get_output_port(int(src_index)).get_name()
            if src_name in shown:
                out.append((src_name, port))
            elif src_name in _PLUMBING and src_name not in seen:
                for k in range(src.num_input_ports()):
                    out += Sources(src_name, k, seen + (src_name,))
        return out

    for name in sorted(shown):
        system = systems[name]
        for k in range(system.num_input_ports()):
            port = system.get_input_port(k)
            for src, src_port in Sources(name, k):
                if _Node(src) == _Node(name):
                    continue
                label = src_port
                if label == "y0":              # a primitive's one output
                    label = src
                elif label.startswith("targets_"):
                    label = "targets (one per unit)"
                elif src == "reflex_sum":
                    label = "reflex total, split per joint type"
                if port.get_data_type() == PortDataType.kAbstractValued:
                    label += " (abstract)"
                if _Node(src) == _UNITS_NODE and src_port == "phase":
                    label = "phase (hip roll unit)"
                edges.setdefault((_Node(src), _Node(name)), set()).add(label)
    lines = ["digraph quadruped {", "  rankdir=LR; newrank=true;",
             '  node [shape=box, style="rounded,filled", fillcolor=white, '
             'fontname="Helvetica", fontsize=11];',
             '  edge [fontname="Helvetica", fontsize=8, color="#555555"];']
    for n, (label, _) in enumerate(_GROUPS):
        members = sorted({_Node(s) for s in shown if _Group(s) == label})
        if not members:
            continue
        lines.append(f'  subgraph cluster_{n} {{ label="{label}"; '
                     f'style="rounded,filled"; fillcolor="#f2f2f2"; '
                     f'fontname="Helvetica"; fontsize=12;')
        for s in members:
            kind = ("CpgUnit ×4" if s == _UNITS_NODE
                    else type(systems[s]).__name__)
            lines.append(f'    "{s}" [label="{s}\\n{kind}"];')
        lines.append("  }")
    for (src, dst), labels in sorted(edges.items()):
        text = "\\n".join(sorted(labels))
        lines.append(f'  "{src}" -> "{dst}" [label="{text}"];')
    lines.append("}")
    return "\n".join(lines) + "\n"


def RenderDot(dot_text: str, path, fmt: str = "png",
              rankdir: str | None = None) -> None:
    """Renders DOT text with Graphviz's ``dot`` (through pydot), e.g.
    Drake's ``GetGraphvizString()`` with ``rankdir="LR"``.

    Raises:
        RuntimeError: pydot or the ``dot`` program is missing (e.g.
            ``apt-get install graphviz``), or the rendering failed.
    """
    from pathlib import Path
    try:
        import pydot
    except ImportError:
        raise RuntimeError("pydot is not installed (pip install pydot)") \
            from None
    graphs = pydot.graph_from_dot_data(dot_text)
    if not graphs:
        raise RuntimeError("pydot could not parse the Graphviz text")
    if rankdir is not None:
        graphs[0].set_rankdir(rankdir)
    try:
        data = graphs[0].create(format=fmt)
    except (OSError, AssertionError) as e:
        reason = str(e).strip().splitlines()[0] if str(e).strip() else \
            type(e).__name__
        raise RuntimeError(f"Graphviz's 'dot' program is needed to render "
                           f"(e.g. apt-get install graphviz): {reason}") \
            from None
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    Path(path).write_bytes(data)
