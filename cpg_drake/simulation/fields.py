"""Dotted field paths into a scenario's plain data: ``cpg.gait``,
``terrain.seed``, ``pushes.0.force_N`` (= ``pushes[0].force_N``).

The paths of ``cpg-drake sweep``, ``validate`` and ``tune`` and of
``scenarios.WithFields``; an error names the path, the part that is
missing and the fields that exist there.
"""

import copy
import dataclasses
import re
import typing


_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def ParseFieldPath(path: str) -> typing.Tuple[typing.Union[str, int], ...]:
    """Splits a field path into keys and list indices.

    ``"pushes.0.force_N"`` and ``"pushes[0].force_N"`` both give
    ``("pushes", 0, "force_N")``.

    Raises:
        ValueError: the path is empty or malformed.
    """
    if not isinstance(path, str) or not path.strip():
        raise ValueError(f"field path {path!r} must be a non-empty string "
                         f"like 'cpg.gait' or 'pushes.0.force_N'")
    tokens = []
    for segment in path.strip().split("."):
        if segment.isdigit():
            if not tokens:
                raise ValueError(f"field path {path!r} cannot start with a "
                                 f"list index")
            tokens.append(int(segment))
            continue
        match = _SEGMENT.match(segment)
        if not match:
            raise ValueError(f"field path {path!r} is malformed at "
                             f"{segment!r}: use names, dots and list indices,"
                             f" e.g. 'pushes.0.force_N' or "
                             f"'pushes[0].force_N'")
        tokens.append(match.group(1))
        tokens.extend(int(i) for i in re.findall(r"\[(\d+)\]",
                                                  match.group(2)))
    return tuple(tokens)


def FormatFieldPath(tokens) -> str:
    """The canonical spelling of parsed path tokens, e.g.
    ``pushes[0].force_N``."""
    text = ""
    for token in tokens:
        if isinstance(token, int):
            text += f"[{token}]"
        else:
            text += ("." if text else "") + token
    return text or "the scenario"


def _Unwrap(tp):
    """Optional[X] -> X."""
    if typing.get_origin(tp) is typing.Union:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1:
            return args[0]
    return tp


def SchemaFieldNames(schema, tokens) -> typing.Optional[typing.List[str]]:
    """The field names of the struct at ``tokens`` under the dataclass
    ``schema`` (from the dataclasses and Drake's ``__fields__``), or None if
    unknown. This finds optional fields that a dump leaves out when unset."""
    if schema is None:
        return None
    try:
        tp = schema
        for token in tokens:
            tp = _Unwrap(tp)
            if isinstance(token, int):
                if typing.get_origin(tp) is not list:
                    return None
                tp = typing.get_args(tp)[0]
                continue
            fields = _StructFields(tp)
            if fields is None or token not in fields:
                return None
            tp = fields[token]
        fields = _StructFields(_Unwrap(tp))
        return None if fields is None else list(fields)
    except Exception:  # the schema is a convenience: never fail on it
        return None


def _StructFields(tp):
    if dataclasses.is_dataclass(tp):
        return typing.get_type_hints(tp)
    fields = getattr(tp, "__fields__", None)  # pydrake's bound structs
    if isinstance(fields, (tuple, list)) and all(
            hasattr(f, "name") for f in fields):
        return {f.name: getattr(f, "type", None) for f in fields}
    return None


def MergeInto(dst: dict, src: dict) -> None:
    """Deep-merges mapping ``src`` into ``dst``; other values replace."""
    for key, value in src.items():
        if isinstance(value, dict) and isinstance(dst.get(key), dict):
            MergeInto(dst[key], value)
        else:
            dst[key] = copy.deepcopy(value)


def SetField(data: dict, path: str, value, schema=None) -> None:
    """Sets the field at ``path`` of the plain scenario dict ``data``.

    A mapping ``value`` is merged into an existing mapping; anything else
    replaces the old value. ``schema`` (e.g. ``Scenario``) names the fields
    that may be missing from ``data`` because they are unset.

    Raises:
        ValueError: the path does not exist (naming the path, the missing
            part and the fields that do exist there).
    """
    tokens = ParseFieldPath(path)
    node = data
    for n, token in enumerate(tokens):
        last = n == len(tokens) - 1
        where = FormatFieldPath(tokens[:n])
        if isinstance(token, int):
            if not isinstance(node, list):
                raise ValueError(f"field {path!r}: {where} is not a list, "
                                 f"so it has no index [{token}]")
            if token >= len(node):
                raise ValueError(
                    f"field {path!r}: {where} has {len(node)} "
                    f"entr{'y' if len(node) == 1 else 'ies'}, so there is no "
                    f"{FormatFieldPath(tokens[:n + 1])} (add one in the base "
                    f"scenario or under overrides, e.g. overrides: "
                    f"{{{tokens[n - 1]}: [{{}}]}})")
        else:
            if not isinstance(node, dict):
                raise ValueError(f"field {path!r}: {where} is a "
                                 f"{type(node).__name__}, not a mapping, so "
                                 f"it has no field {token!r}")
            if token not in node:
                names = SchemaFieldNames(schema, tokens[:n])
                if names is None or token not in names:
                    known = sorted(set(node) | set(names or ()))
                    raise ValueError(f"field {path!r}: {where} has no field "
                                     f"{token!r}; its fields are {known}")
                if not last:
                    if isinstance(tokens[n + 1], int):
                        raise ValueError(
                            f"field {path!r}: "
                            f"{FormatFieldPath(tokens[:n + 1])} is unset, "
                            f"so it has no index [{tokens[n + 1]}]")
                    node[token] = {}
        if last:
            old = node[token] if isinstance(token, int) or token in node \
                else None
            if isinstance(value, dict) and isinstance(old, dict):
                MergeInto(old, value)
            else:
                node[token] = copy.deepcopy(value)
        else:
            node = node[token]
