"""Rejecting bad values: one message format for every config.

``Require(ok, field, allowed, value)`` raises

    ValueError: <field> = <value> is out of range: <allowed>

with ``field`` the value's dotted path in the scenario (e.g.
``reflexes.rpy.k_rpy``); the configs' ``Validate(prefix)`` methods call it
with their own place in the scenario as the prefix.
"""

import math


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


def RequireNumber(value, field: str, *, gt=None, ge=None, lt=None, le=None,
                  integer: bool = False) -> None:
    """A finite number (an int if ``integer``) within the given bounds."""
    parts = []
    ok = IsNumber(value) and (not integer or isinstance(value, int))
    if gt is not None:
        parts.append(f"> {gt:g}")
        ok = ok and value > gt
    if ge is not None:
        parts.append(f">= {ge:g}")
        ok = ok and value >= ge
    if lt is not None:
        parts.append(f"< {lt:g}")
        ok = ok and value < lt
    if le is not None:
        parts.append(f"<= {le:g}")
        ok = ok and value <= le
    kind = "an integer" if integer else "a finite number"
    allowed = f"must be {kind}" + (" " + " and ".join(parts) if parts
                                   else "")
    Require(ok, field, allowed, value)


def RequireChoice(value, field: str, choices) -> None:
    """One of ``choices``."""
    Require(value in tuple(choices), field,
            "one of " + ", ".join(repr(c) for c in choices), value)
