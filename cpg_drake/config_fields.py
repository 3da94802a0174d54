"""Config fields, declared once with their meaning, unit and allowed range.

Every config dataclass of a scenario declares its fields with ``Field``::

    @dataclasses.dataclass
    class FallConfig:
        max_tilt_deg: float = Field(45.0, "roll or pitch that counts as a "
                                    "fall", gt=0, le=90)

From that one declaration, ``ValidateFields`` rejects bad values (with the
field's dotted path in the scenario) and ``cpg_drake.simulation.reference``
writes the field reference (``docs/scenario_reference.md``,
``cpg-drake scenarios --fields``). A config's ``Validate(prefix)`` calls
``ValidateFields`` and adds the checks that involve several fields.

The message of every rejected value has one format:

    <field> = <value> is out of range: <allowed>
"""

import dataclasses
import math
import typing

# Units read off a field name's suffix when Field() gives none.
_UNIT_SUFFIXES = (
    ("_rad_s", "rad/s"), ("_deg_s", "deg/s"), ("_mps2", "m/s²"),
    ("_mps", "m/s"),
    ("_per_s", "1/s"), ("_per_m", "rad/m"), ("_deg", "deg"),
    ("_hz", "Hz"), ("_N", "N"), ("_s", "s"), ("_m", "m"),
)


def IsNumber(value) -> bool:
    """A finite int or float (not a bool)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


def Require(ok: bool, field: str, allowed: str, value) -> None:
    """Raises ValueError naming the field, its value and what is allowed."""
    if not ok:
        raise ValueError(f"{field} = {value!r} is out of range: {allowed}")


def Join(prefix: str, name: str) -> str:
    """The dotted path of ``name`` under ``prefix``."""
    return f"{prefix}.{name}" if prefix else name


def BoundsText(gt=None, ge=None, lt=None, le=None, integer=False) -> str:
    """"must be a finite number > 0 and <= 1", ..."""
    parts = []
    for op, bound in ((">", gt), (">=", ge), ("<", lt), ("<=", le)):
        if bound is not None:
            parts.append(f"{op} {bound:g}")
    kind = "an integer" if integer else "a finite number"
    return f"must be {kind}" + (" " + " and ".join(parts) if parts else "")


def RequireNumber(value, field: str, *, gt=None, ge=None, lt=None, le=None,
                  integer: bool = False) -> None:
    """A finite number (an int if ``integer``) within the given bounds."""
    ok = IsNumber(value) and (not integer or isinstance(value, int))
    ok = ok and (gt is None or value > gt) and (ge is None or value >= ge) \
        and (lt is None or value < lt) and (le is None or value <= le)
    Require(ok, field, BoundsText(gt, ge, lt, le, integer), value)


def RequireChoice(value, field: str, choices) -> None:
    """One of ``choices``."""
    Require(value in tuple(choices), field, ChoicesText(choices), value)


def ChoicesText(choices) -> str:
    """"one of 'a', 'b'"."""
    return "one of " + ", ".join(repr(c) for c in choices)


def Field(default=dataclasses.MISSING, doc: str = "", *, unit=None,
          gt=None, ge=None, lt=None, le=None, choices=None,
          integer: bool = False, factory=None):
    """A dataclass field with its meaning (``doc``, one line), unit (default:
    from the name's suffix, e.g. ``_mps`` is m/s) and allowed values
    (bounds, or ``choices``); ``factory`` for a mutable default."""
    metadata = {"doc": doc, "unit": unit, "choices": choices,
                "integer": integer,
                "bounds": {k: v for k, v in (("gt", gt), ("ge", ge),
                                             ("lt", lt), ("le", le))
                           if v is not None}}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=metadata)
    return dataclasses.field(default=default, metadata=metadata)


def FieldUnit(field: dataclasses.Field) -> str:
    """The unit of a field: declared, or read off its name's suffix."""
    unit = field.metadata.get("unit")
    if unit is not None:
        return unit
    for suffix, name in _UNIT_SUFFIXES:
        if field.name.endswith(suffix):
            return name
    return ""


def Unwrap(tp):
    """(X, optional) for Optional[X]; (tp, False) otherwise."""
    if typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0], True
    return tp, False


def AllowedText(field: dataclasses.Field, tp) -> str:
    """What a field accepts, in words (the message's and the reference's)."""
    meta = field.metadata
    base, optional = Unwrap(tp)
    if meta.get("choices"):
        text = ChoicesText(meta["choices"])
    elif base is bool:
        text = "true or false"
    elif base in (int, float):
        text = BoundsText(integer=meta.get("integer") or base is int,
                          **meta.get("bounds", {}))
    elif base is str:
        text = "text"
    else:
        return ""
    return text + (", or null (unset)" if optional else "")


def ValidateFields(config, prefix: str) -> None:
    """Checks every declared field of the dataclass ``config`` against its
    type, bounds and choices (nested configs by their own ``Validate``)."""
    hints = typing.get_type_hints(type(config))
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        path = Join(prefix, field.name)
        base, optional = Unwrap(hints[field.name])
        if value is None and optional:
            continue
        if dataclasses.is_dataclass(base):
            if hasattr(value, "Validate"):
                value.Validate(path)
            else:
                ValidateFields(value, path)
            continue
        if typing.get_origin(base) in (list, typing.List):
            continue   # lists are validated by their owner
        meta = field.metadata
        allowed = AllowedText(field, hints[field.name])
        if meta.get("choices"):
            Require(value in tuple(meta["choices"]), path, allowed, value)
        elif base is bool:
            Require(isinstance(value, bool), path, allowed, value)
        elif base in (int, float):
            bounds = meta.get("bounds", {})
            integer = meta.get("integer") or base is int
            ok = IsNumber(value) and (not integer or isinstance(value, int))
            ok = ok and all(_Holds(op, value, b) for op, b in bounds.items())
            Require(ok, path, allowed, value)
        elif base is str:
            Require(isinstance(value, str), path, allowed, value)


def _Holds(op, value, bound) -> bool:
    return {"gt": value > bound, "ge": value >= bound, "lt": value < bound,
            "le": value <= bound}[op]
