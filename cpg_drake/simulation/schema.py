"""The scenario's schema: its fields (names, types, defaults, units, allowed
values, meanings) walked from the config dataclasses and Drake's config
structs. Used to check scenario YAML before Drake's ``yaml_load_typed``
reads it, so that every error names the field's dotted path, what was
expected, the valid names and a close match, and to write the field
reference (``docs/scenario_reference.md``, ``cpg-drake scenarios
--fields``).
"""

import dataclasses
import difflib
import math
import typing

from cpg_drake.config_fields import AllowedText, FieldUnit, Unwrap

# Drake's config structs carry no per-field help we can read; the fields a
# user of this library changes, in one line each.
DRAKE_FIELD_DOCS = {
    "MultibodyPlantConfig": {
        "time_step": "the plant's discrete step (0: a continuous plant)",
        "use_sampled_output_ports": "outputs from the last step's state "
                                    "(faster) rather than the current one",
        "penetration_allowance": "point contact: the penetration its "
                                 "stiffness is sized for",
        "stiction_tolerance": "slip speed under which friction sticks",
        "contact_model": "point, hydroelastic or hydroelastic_with_fallback",
        "discrete_contact_approximation": "sap, similar, lagged or tamsi "
                                          "(the PD gains need SAP: not "
                                          "tamsi)",
        "sap_near_rigid_threshold": "SAP's near-rigid regime threshold",
        "contact_surface_representation": "hydroelastic surfaces: polygon "
                                          "or triangle",
        "adjacent_bodies_collision_filters": "no contact between bodies "
                                             "joined by a joint",
    },
    "SimulatorConfig": {
        "integration_scheme": "e.g. explicit_euler, runge_kutta3, "
                              "implicit_euler",
        "max_step_size": "largest integrator step",
        "accuracy": "integrator accuracy (with error control)",
        "use_error_control": "adapt the step to the accuracy",
        "start_time": "the simulation's start time",
        "target_realtime_rate": "slow down to this real-time rate (0: as "
                                "fast as possible)",
        "publish_every_time_step": "publish at every step, not only at "
                                   "publish events",
    },
}

DRAKE_FIELD_UNITS = {"time_step": "s", "penetration_allowance": "m",
                     "stiction_tolerance": "m/s", "max_step_size": "s",
                     "start_time": "s"}


@dataclasses.dataclass(frozen=True)
class SchemaField:
    """One field of a config struct."""

    name: str
    type: object          # the declared type (Optional, List, ...)
    default: object
    doc: str = ""
    unit: str = ""
    allowed: str = ""


def IsStruct(tp) -> bool:
    """A config dataclass or one of Drake's bound config structs."""
    return dataclasses.is_dataclass(tp) or isinstance(
        getattr(tp, "__fields__", None), (tuple, list))


def StructFields(tp, instance=None) -> typing.List[SchemaField]:
    """The fields of a config struct type, with the defaults of
    ``instance`` (default: a default-constructed one)."""
    if dataclasses.is_dataclass(tp):
        hints = typing.get_type_hints(tp)
        instance = tp() if instance is None else instance
        return [SchemaField(
            name=f.name, type=hints[f.name],
            default=getattr(instance, f.name),
            doc=f.metadata.get("doc", ""), unit=FieldUnit(f),
            allowed=AllowedText(f, hints[f.name]))
            for f in dataclasses.fields(tp)]
    instance = tp() if instance is None else instance
    docs = DRAKE_FIELD_DOCS.get(tp.__name__, {})
    return [SchemaField(name=f.name, type=f.type,
                        default=getattr(instance, f.name),
                        doc=docs.get(f.name, ""),
                        unit=DRAKE_FIELD_UNITS.get(f.name, ""),
                        allowed=_DrakeAllowed(f.type))
            for f in tp.__fields__]


def _DrakeAllowed(tp) -> str:
    return {bool: "true or false", float: "a number", int: "an integer",
            str: "text"}.get(tp, "")


def TypeName(tp) -> str:
    """A field type as a user reads it: number, integer, true/false, text,
    list of ..., mapping (struct name), optional."""
    base, optional = Unwrap(tp)
    if typing.get_origin(base) in (list, typing.List):
        (item,) = typing.get_args(base) or (object,)
        text = f"list of {TypeName(item)}"
    elif base is bool:
        text = "true/false"
    elif base is float:
        text = "number"
    elif base is int:
        text = "integer"
    elif base is str:
        text = "text"
    elif IsStruct(base):
        text = f"mapping ({base.__name__})"
    else:
        text = getattr(base, "__name__", str(base))
    return text + (" or null" if optional else "")


# ---------------------------------------------------------------------------
# Checking plain YAML data against the schema.

def _Expected(tp) -> str:
    base, optional = Unwrap(tp)
    text = {bool: "true or false", float: "a number", int: "an integer",
            str: "text"}.get(base)
    if text is None:
        if typing.get_origin(base) in (list, typing.List):
            text = "a list"
        elif IsStruct(base):
            text = f"a mapping of {base.__name__} fields"
        else:
            text = getattr(base, "__name__", str(base))
    return text + (" or null" if optional else "")


def _Fits(value, tp) -> bool:
    base, optional = Unwrap(tp)
    if value is None:
        return optional
    if base is bool:
        return isinstance(value, bool)
    if base is float:
        return (isinstance(value, (int, float)) and
                not isinstance(value, bool))
    if base is int:
        return isinstance(value, int) and not isinstance(value, bool)
    if base is str:
        return isinstance(value, str)
    if typing.get_origin(base) in (list, typing.List):
        return isinstance(value, list)
    if IsStruct(base):
        return isinstance(value, dict)
    return True


def _Where(path: str) -> str:
    return path or "the scenario"


def CheckData(data, schema, path: str = "", what: str = "") -> None:
    """Checks plain YAML data (dicts, lists, scalars) against the struct
    type ``schema``: unknown keys and wrong types raise a ValueError that
    names the dotted path, what was expected, and (for a key) the valid
    names and the closest one.

    Args:
        what: Where the data came from, prefixed to the message (e.g.
            "--scenario-text").
    """
    prefix = f"{what}: " if what else ""
    if not isinstance(data, dict):
        raise ValueError(f"{prefix}{_Where(path)} must be a mapping of "
                         f"fields, got {data!r}")
    fields = {f.name: f for f in StructFields(schema)}
    for key, value in data.items():
        field_path = f"{path}.{key}" if path else str(key)
        if key not in fields:
            names = sorted(fields)
            close = difflib.get_close_matches(str(key), names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else "."
            raise ValueError(f"{prefix}{_Where(path)} has no field "
                             f"{key!r}{hint} Its fields are {names}")
        tp = fields[key].type
        if not _Fits(value, tp):
            raise ValueError(f"{prefix}{field_path} = {value!r}: expected "
                             f"{_Expected(tp)}")
        if isinstance(value, float) and not math.isfinite(value) and \
                Unwrap(tp)[0] in (float, int):
            raise ValueError(f"{prefix}{field_path} = {value!r}: expected a "
                             f"finite number")
        base, _ = Unwrap(tp)
        if value is None:
            continue
        if IsStruct(base):
            CheckData(value, base, field_path, what)
        elif typing.get_origin(base) in (list, typing.List):
            (item,) = typing.get_args(base)
            for n, element in enumerate(value):
                element_path = f"{field_path}[{n}]"
                if IsStruct(item):
                    CheckData(element, item, element_path, what)
                elif not _Fits(element, item):
                    raise ValueError(f"{prefix}{element_path} = {element!r}: "
                                     f"expected {_Expected(item)}")


# ---------------------------------------------------------------------------
# The field reference.

@dataclasses.dataclass(frozen=True)
class ReferenceRow:
    """One row of the field reference."""

    path: str
    type: str
    default: str
    unit: str
    allowed: str
    doc: str


def _Default(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, str):
        return repr(value) if value else "''"
    if isinstance(value, list):
        if all(isinstance(v, (str, int, float)) for v in value):
            return "[" + ", ".join(str(v) for v in value) + "]"
        return f"{len(value)} entries"
    return str(value)


def ReferenceRows(schema, instance=None, prefix: str = ""
                  ) -> typing.List[ReferenceRow]:
    """Every leaf field under the struct ``schema`` (lists by their element
    struct, as ``commands[].time_s``), with the defaults of ``instance``."""
    rows = []
    for f in StructFields(schema, instance):
        path = f"{prefix}.{f.name}" if prefix else f.name
        base, _ = Unwrap(f.type)
        if IsStruct(base):
            rows.append(ReferenceRow(path, TypeName(f.type), "", "", "",
                                     f.doc))
            rows += ReferenceRows(base, f.default, path)
        elif typing.get_origin(base) in (list, typing.List) and \
                IsStruct(typing.get_args(base)[0]):
            item = typing.get_args(base)[0]
            rows.append(ReferenceRow(path, TypeName(f.type),
                                     _Default(f.default), "", "", f.doc))
            rows += ReferenceRows(item, None, f"{path}[]")
        else:
            rows.append(ReferenceRow(path, TypeName(f.type),
                                     _Default(f.default), f.unit,
                                     _Compact(f.allowed), f.doc))
    return rows


def _Compact(allowed: str) -> str:
    """The allowed values without what the type already says."""
    allowed = allowed.replace(", or null (unset)", "")
    if allowed in ("true or false", "text", "must be a finite number",
                   "must be an integer", "a number", "an integer"):
        return ""
    for prefix in ("must be a finite number ", "must be an integer "):
        if allowed.startswith(prefix):
            return allowed[len(prefix):]
    return allowed


def _Cell(text: str) -> str:
    return text.replace("|", "\\|")


def FormatReference(rows, title: bool = True) -> str:
    """The field reference as a Markdown table."""
    lines = []
    if title:
        lines += [
            "# Scenario fields",
            "",
            "Every field of a scenario (`cpg_drake.simulation.scenarios."
            "Scenario`), with its type, default, unit, allowed values and "
            "meaning. Generated from the config dataclasses by `cpg-drake "
            "scenarios --fields --markdown`; a test keeps this file in sync "
            "with the code.",
            "",
            "A scenario is YAML: a named one in `models/scenarios.yaml` "
            "(`cpg-drake scenarios` lists them), your own file of named "
            "scenarios (`--scenario-file FILE --scenario-name NAME`), and "
            "`--scenario-text` on top, e.g. `--scenario-text \"{speed_mps: "
            "0.8, reflexes: {rpy: {k_rpy: 2}}}\"`. Fields you leave out "
            "keep their defaults. Every run writes the resolved scenario, "
            "every field, to `scenario.yaml` next to its `metrics.json`; "
            "that file is itself a scenario (`--scenario-text \"$(cat "
            "out/NAME/scenario.yaml)\"`).",
            "",
            "Lists (`commands`, `pushes`) take mappings with the fields "
            "listed under `commands[]`, `pushes[]`. In sweeps, a list entry "
            "is `pushes.0.force_N` or `pushes[0].force_N`.",
            "",
        ]
    lines += ["| field | type | default | unit | allowed | meaning |",
              "| --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        lines.append(f"| `{r.path}` | {_Cell(r.type)} | {_Cell(r.default)} "
                     f"| {_Cell(r.unit)} | {_Cell(r.allowed)} | "
                     f"{_Cell(r.doc)} |")
    return "\n".join(lines) + "\n"


def FormatReferenceText(rows) -> str:
    """The field reference as plain text for a terminal, one field a line."""
    width = max((len(r.path) for r in rows), default=0)
    out = []
    for r in rows:
        detail = ", ".join(x for x in (r.type, f"default {r.default}"
                                       if r.default else "",
                                       r.unit, r.allowed) if x)
        out.append(f"{r.path:{width}s}  {r.doc}" +
                   (f" [{detail}]" if detail else ""))
    return "\n".join(out) + "\n"
