"""The sweep file format: parsing, expansion into runs, and run ids.

A sweep is many runs of one scenario over a grid, or a seeded random
sample, of scenario fields (``cpg-drake sweep``; ``runner.RunSweep`` runs
one). The results file is described in ``results``, how runs execute in
``backends``, the summary and heat maps in ``report``.

Sweep file format
-----------------
A YAML mapping::

    name: push_robustness            # optional; default: the file's stem
    description: "..."               # optional
    base_scenario: push_2000N        # optional; a named scenario (default:
                                     #   the Scenario defaults)
    base_scenario_file: FILE.yaml    # optional; where base_scenario lives
                                     #   (relative to the sweep file; default
                                     #   models/scenarios.yaml)
    overrides: {duration_s: 8}       # optional; YAML merged into every run
    mode: grid                       # grid (default) or random
    fields:                          # dotted path -> values, in order
      pushes.0.force_N: [500, 1000, 2000]
      pushes[0].direction_deg: {linspace: [-180, 135, 8]}
      reflexes.rpy.enabled: [true, false]
    axes: [pushes.0.force_N, pushes.0.direction_deg]
                                     # optional; heat map x (columns) and y
                                     #   (rows); default the first two fields
    timeout_s: 600                   # optional; wall-clock limit of one run
                                     #   (local pool only); the worker is
                                     #   killed and the run is "crashed"
    save_runs: false                 # optional; true: every run writes its
                                     #   outputs (metrics.json, rpy.png,
                                     #   logs.npz) to DIR/runs/<run_id>/

* Field paths name any field of the resolved scenario: ``speed_mps``,
  ``cpg.gait``, ``terrain.seed``, ``pushes.0.force_N`` (= ``pushes[0].
  force_N``), ``reflexes.body_balance.enabled``, ... (the paths of
  ``cpg_drake.simulation.fields``). A path that does not exist is an error
  naming it; a list index must exist in the base scenario (plus
  ``overrides``). A mapping value is merged into the mapping at the path;
  any other value replaces it. ``null`` sets an optional field unset.
* ``mode: grid``: each field maps to a list of distinct values, or
  ``{linspace: [lo, hi, n]}``; the runs are the Cartesian product, the last
  field varying fastest.
* ``mode: random``: ``samples: N`` runs, drawn with ``seed: S`` (default 0)
  one run after another, the fields in file order, so the same file always
  gives the same runs and a larger ``samples`` extends the list. Each field
  is ``{uniform: [lo, hi]}``, ``{integers: [lo, hi]}`` (both ends
  included), ``{choice: [v1, v2, ...]}``, or a plain list (= choice). The
  draws use only ``random.Random(seed).random()``, whose sequence Python
  keeps stable across versions.

Every run is resolved before anything is simulated: the base scenario is
dumped with ``DumpScenario``, read back as a plain dict, ``overrides`` and
the run's field values are set, and the result is loaded and validated with
``LoadScenario(scenario_text=...)`` and dumped again (the canonical text). A
bad sweep fails fast with a ``ValueError`` that names the run and the field.

A run's id (``RunId``) hashes the canonical scenario YAML, the sweep point
and, in random mode, the sample number: the same run always has the same
id, and a run whose scenario differs in anything (other ``overrides``, a
new base scenario) has another.
"""

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import random
import re
import typing
from pathlib import Path

import yaml

from cpg_drake.io import ReadText
from cpg_drake.simulation.fields import MergeInto, ParseFieldPath, SetField
from cpg_drake.simulation.scenarios import Scenario

MODES = ("grid", "random")

_SWEEP_KEYS = ("name", "description", "base_scenario", "base_scenario_file",
               "overrides", "mode", "fields", "samples", "seed", "axes",
               "timeout_s", "save_runs")

_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


# ----------------------------------------------------------------------------
# Sweep files.

@dataclasses.dataclass
class SweepField:
    """One swept field.

    Attributes:
        path: The path as written in the sweep file (the key of points).
        tokens: The parsed path.
        kind: "values" (grid), "uniform", "integers" or "choice" (random).
        values: The values of "values" and "choice".
        low, high: The range of "uniform" and "integers".
    """

    path: str
    tokens: tuple
    kind: str
    values: typing.Optional[list] = None
    low: typing.Optional[float] = None
    high: typing.Optional[float] = None

    def Draw(self, rng: random.Random):
        """One random value (random mode)."""
        u = rng.random()
        if self.kind == "uniform":
            return self.low + (self.high - self.low) * u
        if self.kind == "integers":
            span = self.high - self.low + 1
            return int(self.low + min(int(u * span), span - 1))
        return copy.deepcopy(self.values[min(int(u * len(self.values)),
                                             len(self.values) - 1)])

    def Describe(self) -> str:
        """A one-line description, e.g. ``uniform in [0, 1]``."""
        if self.kind == "uniform":
            return f"uniform in [{self.low:g}, {self.high:g}]"
        if self.kind == "integers":
            return f"integers in [{self.low}, {self.high}]"
        shown = ", ".join(FormatValue(v) for v in self.values)
        return (f"choice of {{{shown}}}" if self.kind == "choice" else
                f"{len(self.values)} values: {shown}")

    def ToData(self):
        """Plain data for JSON/YAML."""
        if self.kind == "values":
            return copy.deepcopy(self.values)
        if self.kind == "choice":
            return {"choice": copy.deepcopy(self.values)}
        return {self.kind: [self.low, self.high]}


@dataclasses.dataclass
class SweepRun:
    """One resolved run of a sweep.

    Attributes:
        index: Position in the sweep (0-based).
        point: Field path -> value.
        run_id: Stable id (hash of the canonical scenario YAML, the point
            and, in random mode, ``sample``).
        scenario_yaml: The canonical, validated scenario YAML.
        scenario_sha256: Its SHA-256.
        sample: The sample number in random mode, else None.
    """

    index: int
    point: dict
    run_id: str
    scenario_yaml: str
    scenario_sha256: str
    sample: typing.Optional[int] = None


@dataclasses.dataclass
class Sweep:
    """A parsed sweep file (see the module docstring for the format)."""

    name: str
    fields: typing.List[SweepField]
    mode: str = "grid"
    description: str = ""
    base_scenario: typing.Optional[str] = None
    base_scenario_file: typing.Optional[str] = None
    overrides: dict = dataclasses.field(default_factory=dict)
    samples: typing.Optional[int] = None
    seed: int = 0
    axes: typing.List[str] = dataclasses.field(default_factory=list)
    timeout_s: typing.Optional[float] = None
    save_runs: bool = False
    source: typing.Optional[str] = None

    @property
    def field_paths(self) -> typing.List[str]:
        """The swept field paths, in file order."""
        return [f.path for f in self.fields]

    def Points(self) -> typing.List[dict]:
        """The sweep points (field path -> value), in run order. Needs no
        scenario (the base scenario need not exist yet)."""
        if self.mode == "grid":
            return [dict(zip(self.field_paths, combo)) for combo in
                    itertools.product(*[f.values for f in self.fields])]
        rng = random.Random(self.seed)
        return [{f.path: f.Draw(rng) for f in self.fields}
                for _ in range(self.samples)]

    def BaseScenarioData(self, point: typing.Optional[dict] = None) -> dict:
        """The base scenario plus ``overrides`` (and the fields of a
        ``point`` that name no list entry), validated, as a plain dict
        (every field, as ``DumpScenario`` writes it).

        The overrides are loaded onto the named base scenario as its text,
        as ``cpg-drake run --scenario NAME --scenario-text`` does, so a gait
        they (or the point) set brings its own controller as the defaults
        (``LoadScenario``); a dumped base would pin the first gait's."""
        from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario
        try:
            base = LoadScenario(self.base_scenario_file, self.base_scenario)
        except ValueError as e:
            raise ValueError(f"sweep {self.name!r}: base scenario: "
                             f"{e}") from None
        overrides = copy.deepcopy(self.overrides or {})
        for path, value in (point or {}).items():
            tokens = ParseFieldPath(path)
            if any(isinstance(token, int) for token in tokens):
                continue            # a list entry: set on the dump after
            nested = value
            for token in reversed(tokens):
                nested = {token: nested}
            MergeInto(overrides, nested)
        if overrides:
            text = yaml.dump(overrides, Dumper=_Dumper, sort_keys=False)
            try:
                base = LoadScenario(self.base_scenario_file,
                                    self.base_scenario, text,
                                    text_source="overrides")
            except ValueError as e:
                message = str(e)
                if message.startswith("overrides: "):
                    message = message[len("overrides: "):]
                raise ValueError(f"sweep {self.name!r}: overrides: "
                                 f"{message}") from None
        return yaml.load(DumpScenario(base), Loader=_Loader)

    def ScenarioYaml(self, point: dict, base_data: dict = None) -> str:
        """The canonical, validated scenario YAML of one point.

        Raises:
            ValueError: a path does not exist or a value is out of range.
        """
        data = copy.deepcopy(base_data if base_data is not None else
                             self.BaseScenarioData())
        what = f"sweep {self.name!r}, point {FormatPoint(point)}"
        gait = point.get("cpg.gait")
        if gait is not None and gait != data["cpg"]["gait"]:
            # The point's gait, with its own controller as the defaults
            # (and the point's own values, which that gait's ranges check).
            data = self.BaseScenarioData(point)
        for path, value in point.items():
            try:
                SetField(data, path, value, schema=Scenario)
            except ValueError as e:
                raise ValueError(f"{what}: {e}") from None
        return _Canonical(data, what)

    def Runs(self) -> typing.List[SweepRun]:
        """Resolves and validates every run (no simulation).

        Raises:
            ValueError: naming the first bad run and field.
        """
        base = self.BaseScenarioData()
        runs = []
        for index, point in enumerate(self.Points()):
            text = self.ScenarioYaml(point, base)
            sample = index if self.mode == "random" else None
            runs.append(SweepRun(
                index=index, point=point, run_id=RunId(text, point, sample),
                scenario_yaml=text, scenario_sha256=_Sha256(text),
                sample=sample))
        return runs

    def ToData(self) -> dict:
        """The sweep as a plain dict (the sweep-file format)."""
        data = {"name": self.name}
        if self.description:
            data["description"] = self.description
        if self.base_scenario is not None:
            data["base_scenario"] = self.base_scenario
        if self.base_scenario_file is not None:
            data["base_scenario_file"] = self.base_scenario_file
        if self.overrides:
            data["overrides"] = copy.deepcopy(self.overrides)
        data["mode"] = self.mode
        data["fields"] = {f.path: f.ToData() for f in self.fields}
        if self.mode == "random":
            data["samples"] = self.samples
            data["seed"] = self.seed
        data["axes"] = list(self.axes)
        if self.timeout_s is not None:
            data["timeout_s"] = self.timeout_s
        data["save_runs"] = self.save_runs
        return data

    def ToYaml(self) -> str:
        """The sweep as sweep-file YAML."""
        return yaml.dump(self.ToData(), Dumper=_Dumper, sort_keys=False)


def _Canonical(data: dict, what: str) -> str:
    from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario
    text = yaml.dump(data, Dumper=_Dumper, sort_keys=False)
    try:
        scenario = LoadScenario(scenario_text=text)
    except ValueError as e:
        message = str(e)
        if message.startswith("--scenario-text: "):
            message = message[len("--scenario-text: "):]
        raise ValueError(f"{what}: {message}") from None
    return DumpScenario(scenario)


def _Sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def RunId(scenario_yaml: str, point: dict,
          sample: typing.Optional[int] = None) -> str:
    """The stable id of a run: 16 hex digits of a SHA-256 over the
    canonical scenario YAML, the point and (random mode) the sample
    number."""
    key = {"scenario": scenario_yaml, "point": JsonSafe(point)}
    if sample is not None:
        key["sample"] = sample
    return _Sha256(json.dumps(key, sort_keys=True, separators=(",", ":")))[:16]


def _Number(value, what, integer=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or \
            not math.isfinite(value) or (integer and not isinstance(value,
                                                                    int)):
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{what} must be {kind}, got {value!r}")
    return value


def _ParseField(path, spec, mode) -> SweepField:
    what = f"fields: {path!r}"
    tokens = ParseFieldPath(path)
    if isinstance(spec, dict):
        if len(spec) != 1:
            raise ValueError(f"{what}: a mapping spec has exactly one key "
                             f"(linspace, uniform, integers or choice), got "
                             f"{sorted(spec)}")
        (kind, arg), = spec.items()
        allowed = ("linspace",) if mode == "grid" else (
            "uniform", "integers", "choice")
        if kind not in allowed:
            raise ValueError(f"{what}: {kind!r} is not allowed in {mode} "
                             f"mode (allowed: {list(allowed)}, or a list of "
                             f"values)")
        if kind == "choice":
            if not isinstance(arg, list) or not arg:
                raise ValueError(f"{what}: choice needs a non-empty list")
            return SweepField(path, tokens, "choice", values=list(arg))
        if not isinstance(arg, list) or len(arg) != (3 if kind == "linspace"
                                                     else 2):
            shape = "[lo, hi, n]" if kind == "linspace" else "[lo, hi]"
            raise ValueError(f"{what}: {kind} needs {shape}, got {arg!r}")
        if kind == "linspace":
            lo = _Number(arg[0], f"{what}: linspace lo")
            hi = _Number(arg[1], f"{what}: linspace hi")
            n = _Number(arg[2], f"{what}: linspace n", integer=True)
            if n < 1:
                raise ValueError(f"{what}: linspace n must be >= 1, got {n}")
            values = [lo] if n == 1 else [
                _Clean(lo + (hi - lo) * i / (n - 1)) for i in range(n)]
            return _GridField(path, tokens, values, what)
        integer = kind == "integers"
        lo = _Number(arg[0], f"{what}: {kind} lo", integer)
        hi = _Number(arg[1], f"{what}: {kind} hi", integer)
        if hi < lo:
            raise ValueError(f"{what}: {kind} needs lo <= hi, got "
                             f"[{lo}, {hi}]")
        return SweepField(path, tokens, kind, low=lo if integer else
                          float(lo), high=hi if integer else float(hi))
    if isinstance(spec, list):
        if not spec:
            raise ValueError(f"{what}: the list of values is empty")
        if mode == "random":
            return SweepField(path, tokens, "choice", values=list(spec))
        return _GridField(path, tokens, list(spec), what)
    raise ValueError(f"{what}: expected a list of values or a mapping like "
                     f"{{linspace: [lo, hi, n]}} (grid) / {{uniform: [lo, "
                     f"hi]}} (random), got {spec!r}")


def _Clean(x: float) -> float:
    """Rounds away float noise (0.30000000000000004 -> 0.3)."""
    return float(f"{x:.12g}")


def _GridField(path, tokens, values, what):
    seen = set()
    for value in values:
        key = json.dumps(JsonSafe(value), sort_keys=True)
        if key in seen:
            raise ValueError(f"{what}: the value {value!r} is listed twice")
        seen.add(key)
    return SweepField(path, tokens, "values", values=values)


def ParseSweep(data, source=None, name: str = None) -> Sweep:
    """Parses a sweep from a mapping or YAML text (see the module docstring).

    Args:
        data: The sweep as a dict, or YAML text.
        source: The sweep file, if any (``base_scenario_file`` is relative
            to its directory).
        name: The default name (when ``data`` has none).

    Raises:
        ValueError: naming the bad key or field.
    """
    data = ReadMapping(data, "sweep", _SWEEP_KEYS)
    sweep_name = data.get("name", name or "sweep")
    if not isinstance(sweep_name, str) or not sweep_name.strip():
        raise ValueError(f"name must be a non-empty string, got "
                         f"{sweep_name!r}")
    mode = data.get("mode", "grid")
    if mode not in MODES:
        raise ValueError(f"mode must be one of {list(MODES)}, got {mode!r}")
    fields_data = data.get("fields")
    if not isinstance(fields_data, dict) or not fields_data:
        raise ValueError("fields must map at least one field path to its "
                         "values, e.g. fields: {speed_mps: [0.5, 1.0]}")
    fields = [_ParseField(str(path), spec, mode)
              for path, spec in fields_data.items()]
    by_tokens = {}
    for f in fields:
        for other_tokens, other in by_tokens.items():
            shorter = min(len(f.tokens), len(other_tokens))
            if f.tokens[:shorter] == other_tokens[:shorter]:
                raise ValueError(f"fields: {f.path!r} and {other!r} overlap "
                                 f"(the same field, or one inside the "
                                 f"other)")
        by_tokens[f.tokens] = f.path
    samples, seed = data.get("samples"), data.get("seed", 0)
    if mode == "random":
        if samples is None:
            raise ValueError("mode: random needs samples: N (the number of "
                             "runs)")
        _Number(samples, "samples", integer=True)
        if samples < 1:
            raise ValueError(f"samples must be >= 1, got {samples}")
        _Number(seed, "seed", integer=True)
    else:
        for key in ("samples", "seed"):
            if key in data:
                raise ValueError(f"{key} is only for mode: random (a grid "
                                 f"runs every combination)")
    axes = data.get("axes")
    if axes is None:
        axes = [f.path for f in fields[:2]]
    else:
        if isinstance(axes, str) or not isinstance(axes, list) or \
                not 1 <= len(axes) <= 2:
            raise ValueError(f"axes must list one or two swept fields, got "
                             f"{axes!r}")
        resolved = []
        for axis in axes:
            tokens = ParseFieldPath(str(axis))
            if tokens not in by_tokens:
                raise ValueError(f"axes: {axis!r} is not a swept field; the "
                                 f"fields are {[f.path for f in fields]}")
            resolved.append(by_tokens[tokens])
        if len(resolved) == 2 and resolved[0] == resolved[1]:
            raise ValueError(f"axes: the two axes are the same field "
                             f"{resolved[0]!r}")
        axes = resolved
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise ValueError(f"overrides must be a mapping of scenario fields, "
                         f"got {overrides!r}")
    base = data.get("base_scenario")
    if base is not None and not isinstance(base, str):
        raise ValueError(f"base_scenario must be a scenario name, got "
                         f"{base!r}")
    base_file = data.get("base_scenario_file")
    if base_file is not None:
        if base is None:
            raise ValueError("base_scenario_file needs base_scenario (the "
                             "name of a scenario in it)")
        path = Path(str(base_file))
        if not path.is_absolute() and source is not None:
            path = Path(source).parent / path
        base_file = str(path)
    timeout = data.get("timeout_s")
    if timeout is not None:
        _Number(timeout, "timeout_s")
        if timeout <= 0:
            raise ValueError(f"timeout_s must be > 0 s, got {timeout}")
    save_runs = data.get("save_runs", False)
    if not isinstance(save_runs, bool):
        raise ValueError(f"save_runs must be true or false, got "
                         f"{save_runs!r}")
    description = data.get("description", "")
    return Sweep(name=sweep_name.strip(), fields=fields, mode=mode,
                 description=str(description or ""), base_scenario=base,
                 base_scenario_file=base_file, overrides=overrides,
                 samples=samples if mode == "random" else None,
                 seed=seed if mode == "random" else 0, axes=axes,
                 timeout_s=timeout, save_runs=save_runs,
                 source=str(source) if source is not None else None)


def LoadSweep(path) -> Sweep:
    """Loads a sweep file (see the module docstring for the format).

    Raises:
        ValueError: the file is missing or not valid, naming the problem.
    """
    path = Path(path)
    text = ReadText(path, "sweep file")
    try:
        return ParseSweep(text, source=path, name=path.stem)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def ShippedSweepsDir() -> Path:
    """``models/sweeps`` (or the installed ``cpg_drake.models/sweeps``)."""
    from cpg_drake.resources import ModelsDir
    return ModelsDir() / "sweeps"


# ----------------------------------------------------------------------------
# Values as data and as text (run ids, records, the summary, file names).

def JsonSafe(obj):
    """Plain JSON data: numpy scalars/arrays to Python, tuples to lists,
    non-finite floats to None, other objects to str."""
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): JsonSafe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [JsonSafe(v) for v in obj]
    if hasattr(obj, "dtype") and hasattr(obj, "tolist"):  # numpy
        return JsonSafe(obj.tolist())
    return str(obj)


def FormatValue(value) -> str:
    """A field value as the summary shows it: ``null``, ``true``, ``0.5``,
    ``trot``, or compact JSON for mappings and lists."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (dict, list)):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def FormatPoint(point: dict) -> str:
    """A sweep point as one line, e.g. ``{speed_mps: 0.3, cpg.gait: trot}``."""
    return "{" + ", ".join(f"{k}: {FormatValue(v)}"
                           for k, v in point.items()) + "}"


def ReadMapping(data, what: str, keys) -> dict:
    """A study file (sweep, suite, tune file) as a mapping: ``data`` as
    given, or parsed when YAML text; refuses non-mappings and keys not in
    ``keys``, naming ``what`` ("sweep", "suite", "tune file").

    Raises:
        ValueError: naming the YAML error or the unknown keys.
    """
    if isinstance(data, str):
        try:
            data = yaml.load(data, Loader=_Loader)
        except yaml.YAMLError as e:
            raise ValueError(f"{what} is not valid YAML: "
                             f"{str(e).splitlines()[0]}") from None
    if not isinstance(data, dict):
        article = "an" if what[0] in "aeiou" else "a"
        raise ValueError(f"{article} {what} must be a YAML mapping, got "
                         f"{type(data).__name__}")
    unknown = [k for k in data if k not in keys]
    if unknown:
        noun = what.split()[0]
        raise ValueError(f"unknown {noun} key(s) {unknown}; the keys are "
                         f"{list(keys)}")
    return data


def SafeName(text: str) -> str:
    """``text`` as a file name: runs of other characters than letters and
    digits become ``_`` (``pushes.0.force_N`` -> ``pushes_0_force_N``)."""
    return re.sub(r"[^A-Za-z0-9]+", "_", text).strip("_")
