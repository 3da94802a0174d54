"""Sweeps: many runs of one scenario over a grid, or a seeded random sample,
of scenario fields, on a local process pool or a Dask cluster, with resume,
crash isolation, a summary and success-rate heat maps.

    cpg-drake sweep models/sweeps/example_flat.yaml --workers 2
    cpg-drake sweep SWEEP.yaml --scheduler tcp://host:8786 --out DIR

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
  force_N``), ``reflexes.body_balance.enabled``, ... A path that does not
  exist is an error naming it; a list index must exist in the base scenario
  (plus ``overrides``). A mapping value is merged into the mapping at the
  path; any other value replaces it. ``null`` sets an optional field unset.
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

Outputs (DIR, default ``out/sweeps/<name>``)
--------------------------------------------
* ``results.jsonl``: one JSON object per finished run, appended as each run
  finishes with one write + flush + fsync: ``run_id`` (a hash of the
  canonical scenario YAML, the sweep point and, in random mode, the sample
  number), ``index``, ``point`` (field -> value), ``status`` (``ok``: the
  run function returned metrics; ``failed``: it raised; ``crashed``: the
  worker process died or timed out), ``success`` (``ok`` and
  ``metrics.success``), ``failure_reason``, ``error``, ``metrics``,
  ``wall_time_s``, ``host``, ``pid``, ``backend``, ``started_at``,
  ``finished_at``, ``scenario_sha256`` and ``scenario_yaml`` (rerun one with
  ``cpg-drake run --scenario-text "$(jq -r .scenario_yaml ...)"``). Non-finite
  floats are written as null (the file is strict JSON).
  Rerunning the same sweep skips every run already recorded (with
  ``--retry-failed``, failed and crashed runs are run again; the last line of
  a run id wins). A truncated last line (the sweep was killed mid-write) is
  skipped when reading and cut off before appending.
* ``summary.md`` / ``summary.json``: the sweep, the counts, the success rate
  overall and per value of each field (numeric fields with many distinct
  values, e.g. random ``uniform`` ones, in 6 equal bins), a table over the
  two axes, common failure reasons and the errored runs. Success rates are
  over the runs that completed (status ``ok``); failed and crashed runs are
  counted separately, as errors.
* ``heatmap.png`` (the two axes) and, with three or four fields,
  ``heatmap_<x>_vs_<y>.png`` for the other pairs: success rate per cell,
  annotated with the rate and successes/completed runs.
* ``sweep.yaml``: the sweep as parsed; ``workers.log``: the stdout/stderr of
  the local worker processes (Drake's warnings would break the progress
  bar).

Backends
--------
* Local (default): ``workers`` processes started with the ``spawn`` method.
  Not ``fork``: the parent has threads by then (tqdm's monitor, OpenBLAS's
  pool, in a notebook Meshcat's server and ZMQ), and a forked child inherits
  their locks but not the threads, which can deadlock; pydrake does not
  promise to be fork-safe. Each worker gets one run at a time (scenario YAML
  in, metrics out) and builds its own diagram (diagrams, contexts and config
  structs do not pickle), so when a worker dies the run it had is known: it
  is recorded as ``crashed`` with the exit code or signal, and a fresh
  worker takes the next run. Scripts that call ``RunSweep`` need the usual
  ``if __name__ == "__main__":`` guard, and a custom ``run_fn`` must be a
  module-level function of an importable module.
* ``workers=0``: in this process, one run after another (debugging).
* Dask: ``scheduler`` is the address of a running Dask scheduler (or a
  ``distributed.Client``); cpg-drake must be installed on every worker.
  Start workers with one thread each, e.g. ``dask worker tcp://host:8786
  --nworkers 8 --nthreads 1``: a simulation holds the GIL most of the time
  (our systems are Python), so threads would not run runs in parallel.
  A run whose worker dies is retried by Dask up to
  ``distributed.scheduler.allowed-failures`` times, then recorded as
  ``crashed`` (``KilledWorker``). ``timeout_s`` is not enforced there, and
  with ``save_runs`` DIR must be on a file system the workers share.
"""

import copy
import dataclasses
import datetime
import hashlib
import itertools
import json
import math
import os
import pickle
import random
import re
import signal
import socket
import sys
import time
import traceback
import typing
import warnings
from pathlib import Path

import yaml

from cpg_drake.io import ReadText, WriteJsonAtomic, WriteTextAtomic
from cpg_drake.simulation.fields import MergeInto, ParseFieldPath, SetField
from cpg_drake.simulation.scenarios import Scenario

RESULTS_FILE = "results.jsonl"
SUMMARY_FILE = "summary.md"
STATUS_OK = "ok"
STATUS_FAILED = "failed"
STATUS_CRASHED = "crashed"
MODES = ("grid", "random")

_SWEEP_KEYS = ("name", "description", "base_scenario", "base_scenario_file",
               "overrides", "mode", "fields", "samples", "seed", "axes",
               "timeout_s", "save_runs")
_EXIT_RUN_ERRORS = 1
_EXIT_INTERRUPTED = 130
_MAX_CATEGORIES = 12
_BINS = 6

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
        shown = ", ".join(_Fmt(v) for v in self.values)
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

    def BaseScenarioData(self) -> dict:
        """The base scenario plus ``overrides``, validated, as a plain
        dict (every field, as ``DumpScenario`` writes it)."""
        from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario
        try:
            base = LoadScenario(self.base_scenario_file, self.base_scenario)
        except ValueError as e:
            raise ValueError(f"sweep {self.name!r}: base scenario: "
                             f"{e}") from None
        data = yaml.load(DumpScenario(base), Loader=_Loader)
        if self.overrides:
            MergeInto(data, self.overrides)
            data = yaml.load(_Canonical(data, f"sweep {self.name!r}: "
                                              f"overrides"), Loader=_Loader)
        return data

    def ScenarioYaml(self, point: dict, base_data: dict = None) -> str:
        """The canonical, validated scenario YAML of one point.

        Raises:
            ValueError: a path does not exist or a value is out of range.
        """
        data = copy.deepcopy(base_data if base_data is not None else
                             self.BaseScenarioData())
        what = f"sweep {self.name!r}, point {_FmtPoint(point)}"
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
    key = {"scenario": scenario_yaml, "point": _JsonSafe(point)}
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
        key = json.dumps(_JsonSafe(value), sort_keys=True)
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
    if isinstance(data, str):
        try:
            data = yaml.load(data, Loader=_Loader)
        except yaml.YAMLError as e:
            raise ValueError(f"sweep is not valid YAML: "
                             f"{str(e).splitlines()[0]}") from None
    if not isinstance(data, dict):
        raise ValueError(f"a sweep must be a YAML mapping, got "
                         f"{type(data).__name__}")
    unknown = [k for k in data if k not in _SWEEP_KEYS]
    if unknown:
        raise ValueError(f"unknown sweep key(s) {unknown}; the keys are "
                         f"{list(_SWEEP_KEYS)}")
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
# results.jsonl.

def _JsonSafe(obj):
    """Plain JSON data: numpy scalars/arrays to Python, tuples to lists,
    non-finite floats to None, other objects to str."""
    if obj is None or isinstance(obj, (bool, str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {str(k): _JsonSafe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, set)):
        return [_JsonSafe(v) for v in obj]
    if hasattr(obj, "dtype") and hasattr(obj, "tolist"):  # numpy
        return _JsonSafe(obj.tolist())
    if isinstance(obj, Path):
        return str(obj)
    return str(obj)


def AppendResult(path, record: dict) -> None:
    """Appends ``record`` to a JSON-lines file as one complete line, with a
    single write, flush and fsync (so a kill never leaves half a line
    behind a finished one)."""
    line = json.dumps(_JsonSafe(record), allow_nan=False,
                      separators=(",", ":")) + "\n"
    data = line.encode("utf-8")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
    try:
        view = memoryview(data)
        while view:
            written = os.write(fd, view)
            view = view[written:]
        os.fsync(fd)
    finally:
        os.close(fd)


def ReadResults(path) -> typing.List[dict]:
    """The records of a results file, in file order; a missing file is
    empty. Lines that are not complete JSON objects (a truncated last line
    of an interrupted sweep) are skipped with a warning."""
    path = Path(path)
    if not path.exists():
        return []
    records = []
    lines = path.read_bytes().split(b"\n")
    for number, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            record = json.loads(line.decode("utf-8"))
            if not isinstance(record, dict) or "run_id" not in record:
                raise ValueError("not a run record")
        except ValueError:
            last = number >= len(lines) - 1
            what = "the truncated last" if last else "corrupt"
            warnings.warn(f"{path}: skipping {what} line {number}",
                          stacklevel=2)
            continue
        records.append(record)
    return records


def _CutPartialLine(path: Path) -> None:
    """Drops an unterminated last line so the next append starts clean."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with open(path, "rb+") as f:
        f.seek(-1, os.SEEK_END)
        if f.read(1) == b"\n":
            return
        f.seek(0)
        data = f.read()
        keep = data.rfind(b"\n") + 1
        warnings.warn(f"{path}: cutting off a truncated last line "
                      f"({len(data) - keep} bytes)", stacklevel=3)
        f.truncate(keep)
        f.flush()
        os.fsync(f.fileno())


def LatestResults(records) -> typing.Dict[str, dict]:
    """run_id -> its last record."""
    latest = {}
    for record in records:
        latest[record["run_id"]] = record
    return latest


# ----------------------------------------------------------------------------
# Running one task (in a worker).

def RunScenarioYaml(scenario_yaml: str, out_dir=None, name: str = "") -> dict:
    """The default run function: loads the scenario YAML, builds its own
    diagram, simulates with ``RunScenario`` and returns the metrics."""
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    scenario = LoadScenario(scenario_text=scenario_yaml)
    return RunScenario(scenario, out_dir, name).metrics


def _Now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(
        timespec="seconds")


def _OneLine(e: BaseException) -> str:
    text = str(e).strip()
    return f"{type(e).__name__}: {text.splitlines()[0]}" if text else \
        type(e).__name__


def _ExecuteTask(task: dict) -> dict:
    """Runs one task; never raises. Returns the worker's part of the
    record."""
    outcome = {"host": socket.gethostname(), "pid": os.getpid(),
               "started_at": _Now()}
    start = time.perf_counter()
    try:
        metrics = task["run_fn"](task["scenario_yaml"], task["run_dir"],
                                 task["name"])
        if not isinstance(metrics, dict):
            raise TypeError(f"the run function returned "
                            f"{type(metrics).__name__}, not a metrics dict")
        outcome.update(status=STATUS_OK, metrics=_JsonSafe(metrics),
                       error=None)
    except (Exception, SystemExit) as e:
        outcome.update(status=STATUS_FAILED, metrics=None, error=_OneLine(e),
                       traceback_tail=traceback.format_exc().splitlines()[-6:])
    outcome["wall_time_s"] = time.perf_counter() - start
    outcome["finished_at"] = _Now()
    return outcome


def _ExecutePayload(payload: bytes) -> dict:
    try:
        task = pickle.loads(payload)
    except Exception as e:
        return {"status": STATUS_FAILED, "metrics": None,
                "error": f"the worker could not load the task: {_OneLine(e)}",
                "host": socket.gethostname(), "pid": os.getpid(),
                "wall_time_s": 0.0, "started_at": _Now(),
                "finished_at": _Now()}
    return _ExecuteTask(task)


def _WorkerMain(conn, log_path) -> None:
    """A local worker: one pickled task in, one JSON outcome out, until an
    empty message or the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent handles ^C
    if log_path:
        try:
            fd = os.open(log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT,
                         0o666)
            sys.stdout.flush()
            sys.stderr.flush()
            os.dup2(fd, 1)
            os.dup2(fd, 2)
            os.close(fd)
            print(f"[{_Now()}] worker pid {os.getpid()} started",
                  flush=True)
        except OSError:
            pass
    try:
        conn.send_bytes(_READY)
    except (OSError, ValueError):
        return
    while True:
        try:
            payload = conn.recv_bytes()
        except (EOFError, OSError):
            return
        if not payload:
            return
        outcome = _ExecutePayload(payload)
        sys.stdout.flush()
        sys.stderr.flush()
        try:
            conn.send_bytes(json.dumps(outcome).encode("utf-8"))
        except (OSError, ValueError):
            return


_READY = b"ready"


class WorkerStartError(RuntimeError):
    """A local worker process died before it was ready (an environment
    problem, not a run's): the sweep stops."""


def _ExitReason(exitcode) -> str:
    if exitcode is None:
        return "the worker process died (exit code unknown)"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the worker process was killed by {name}"
    return f"the worker process died (exit code {exitcode})"


class _LocalWorker:
    def __init__(self, ctx, log_path, number):
        parent, child = ctx.Pipe(duplex=True)
        self.process = ctx.Process(target=_WorkerMain,
                                   args=(child, log_path),
                                   name=f"cpg-sweep-worker-{number}",
                                   daemon=True)
        self.process.start()
        child.close()
        self.conn = parent
        self.task = None
        self.started = None
        self.ready = False

    def Stop(self, wait_s: float) -> None:
        try:
            if self.task is None and self.process.is_alive():
                self.conn.send_bytes(b"")
                self.process.join(wait_s)
        except (OSError, ValueError):
            pass
        if self.process.is_alive():
            self.process.terminate()
            self.process.join(2.0)
        if self.process.is_alive():
            self.process.kill()
            self.process.join(2.0)
        self.conn.close()


def _LocalOutcomes(tasks, workers, start_method, timeout_s, log_path):
    """Runs tasks on ``workers`` local processes; yields (task, outcome) as
    each finishes. A worker that dies or times out is replaced."""
    import multiprocessing
    from multiprocessing.connection import wait

    ctx = multiprocessing.get_context(start_method)
    pending = list(reversed(tasks))
    pool = []
    started = 0
    try:
        while pending or any(w.task is not None for w in pool):
            for worker in [w for w in pool if w.task is None and
                           not w.process.is_alive()]:
                worker.Stop(0.0)  # died while idle (killed from outside)
                pool.remove(worker)
            while pending and (len(pool) < workers or
                               any(w.task is None for w in pool)):
                idle = [w for w in pool if w.task is None]
                if idle:
                    worker = idle[0]
                else:
                    started += 1
                    worker = _LocalWorker(ctx, log_path, started)
                    pool.append(worker)
                task = pending.pop()
                worker.task, worker.started = task, time.time()
                try:
                    worker.conn.send_bytes(pickle.dumps(task))
                except (OSError, ValueError):
                    pass  # died already: found below by its sentinel
            busy = [w for w in pool if w.task is not None]
            wait_s = 1.0
            if timeout_s:
                wait_s = max(0.01, min([wait_s] + [
                    w.started + timeout_s - time.time() for w in busy
                    if w.ready]))
            ready = set(wait([w.conn for w in busy] +
                             [w.process.sentinel for w in busy], wait_s))
            for worker in busy:
                outcome = None
                if worker.conn in ready or worker.process.sentinel in ready:
                    try:
                        while outcome is None and worker.conn.poll():
                            message = worker.conn.recv_bytes()
                            if message == _READY:
                                worker.ready = True
                                worker.started = time.time()  # for timeout_s
                            else:
                                outcome = json.loads(message)
                    except (EOFError, OSError):
                        outcome = None
                    if outcome is None and not worker.process.is_alive():
                        worker.process.join(1.0)
                        reason = _ExitReason(worker.process.exitcode)
                        if not worker.ready:
                            raise WorkerStartError(
                                f"a local sweep worker failed to start "
                                f"({reason}); see its error above. A script "
                                f"that calls RunSweep must do so under "
                                f"`if __name__ == '__main__':` (workers are "
                                f"started with {start_method!r})")
                        outcome = _CrashOutcome(worker, reason)
                elif timeout_s and worker.ready and \
                        time.time() - worker.started > timeout_s:
                    worker.process.kill()
                    worker.process.join(2.0)
                    outcome = _CrashOutcome(
                        worker, f"timed out after {timeout_s:g} s (the worker"
                                f" was killed)")
                if outcome is None:
                    continue
                task = worker.task
                worker.task = None
                if not worker.process.is_alive():
                    worker.Stop(0.0)
                    pool.remove(worker)
                yield task, outcome
    finally:
        for worker in pool:
            worker.Stop(2.0 if worker.task is None else 0.0)


def _CrashOutcome(worker, reason) -> dict:
    return {"status": STATUS_CRASHED, "metrics": None, "error": reason,
            "host": socket.gethostname(), "pid": worker.process.pid,
            "wall_time_s": time.time() - worker.started,
            "started_at": datetime.datetime.fromtimestamp(
                worker.started, datetime.timezone.utc).isoformat(
                timespec="seconds"),
            "finished_at": _Now()}


def _DaskOutcomes(tasks, scheduler):
    """Runs tasks on a Dask cluster; yields (task, outcome) as each
    finishes."""
    try:
        import distributed
    except ImportError:
        raise ValueError("--scheduler needs Dask distributed: pip install "
                         "'cpg-drake[dask]'") from None
    own_client = None
    if isinstance(scheduler, distributed.Client):
        client = scheduler
    else:
        address = getattr(scheduler, "scheduler_address", scheduler)
        try:
            # The connect timeout is distributed.comm.timeouts.connect.
            client = own_client = distributed.Client(address)
        except (OSError, TimeoutError, ValueError) as e:
            raise ValueError(f"cannot connect to the Dask scheduler at "
                             f"{address}: {_OneLine(e)}") from None
    token = os.urandom(4).hex()
    futures = {}
    try:
        for task in tasks:
            future = client.submit(
                _ExecuteTask, task, pure=False,
                key=f"cpg-sweep-{task['run_id']}-{token}")
            futures[future] = task
        for future in distributed.as_completed(list(futures)):
            task = futures.pop(future)
            try:
                outcome = future.result()
            except Exception as e:  # KilledWorker, a lost connection, ...
                outcome = {"status": STATUS_CRASHED, "metrics": None,
                           "error": f"Dask: {_OneLine(e)}",
                           "host": None, "pid": None, "wall_time_s": None,
                           "started_at": None, "finished_at": _Now()}
            future.release()
            yield task, outcome
    finally:
        if futures:
            try:
                client.cancel(list(futures))
            except Exception:
                pass
        if own_client is not None:
            own_client.close()


def _InProcessOutcomes(tasks):
    for task in tasks:
        yield task, _ExecuteTask(task)


# ----------------------------------------------------------------------------
# Running a sweep.

def DefaultWorkers() -> int:
    """The CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:
        return max(1, os.cpu_count() or 1)


def _Record(sweep, run, outcome, backend, run_dir) -> dict:
    metrics = outcome.get("metrics")
    ok = outcome["status"] == STATUS_OK
    record = {
        "run_id": run.run_id,
        "sweep": sweep.name,
        "index": run.index,
        "point": _JsonSafe(run.point),
        "status": outcome["status"],
        "success": bool(ok and metrics and metrics.get("success")),
        "failure_reason": (metrics.get("failure_reason") if ok and metrics
                           else outcome.get("error")),
        "error": outcome.get("error"),
        "metrics": metrics,
        "wall_time_s": outcome.get("wall_time_s"),
        "host": outcome.get("host"),
        "pid": outcome.get("pid"),
        "backend": backend,
        "started_at": outcome.get("started_at"),
        "finished_at": outcome.get("finished_at"),
    }
    if run.sample is not None:
        record["sample"] = run.sample
    if outcome.get("traceback_tail"):
        record["traceback_tail"] = outcome["traceback_tail"]
    if run_dir is not None:
        record["run_dir"] = run_dir
    record["scenario_sha256"] = run.scenario_sha256
    record["scenario_yaml"] = run.scenario_yaml
    return record


def RunSweep(sweep: Sweep, out_dir, workers: typing.Optional[int] = None,
             scheduler=None, progress: bool = True,
             retry_failed: bool = False, run_fn=None,
             start_method: str = "spawn",
             summarize: bool = True) -> typing.List[dict]:
    """Runs every run of ``sweep`` not yet recorded in
    ``out_dir/results.jsonl``, appending a record as each finishes.

    Args:
        sweep: From ``LoadSweep`` or ``ParseSweep``.
        out_dir: The output directory (created).
        workers: Local worker processes (default: the CPU count; 0: run in
            this process). Not with ``scheduler``.
        scheduler: A Dask scheduler address (``tcp://host:8786``), a
            ``distributed.Client`` or a cluster object.
        progress: Show a tqdm bar on stderr (runs, failures, errors, ETA).
        retry_failed: Run failed and crashed runs again.
        run_fn: ``fn(scenario_yaml, run_dir, name) -> metrics dict``
            (default ``RunScenarioYaml``); module-level, so it pickles.
        start_method: The multiprocessing start method of local workers.
        summarize: Write the summary and heat maps at the end (also when
            interrupted).

    Returns:
        The records of the sweep's runs (also those recorded before), in
        sweep order; runs that never finished are missing.

    Raises:
        ValueError: a bad sweep (before anything runs) or bad arguments.
    """
    if workers is not None and scheduler is not None:
        raise ValueError("use workers (a local pool) or scheduler (Dask), "
                         "not both")
    if workers is not None and (isinstance(workers, bool) or
                                not isinstance(workers, int) or workers < 0):
        raise ValueError(f"workers must be an integer >= 0, got {workers!r}")
    run_fn = run_fn or RunScenarioYaml
    if not callable(run_fn):
        raise ValueError(f"run_fn must be callable, got {run_fn!r}")
    if (scheduler is not None or workers != 0):
        try:
            pickle.dumps(run_fn)
        except Exception as e:
            raise ValueError(f"run_fn must be a module-level function (it is "
                             f"sent to worker processes): {_OneLine(e)}"
                             ) from None
    runs = sweep.Runs()  # fails fast, before anything is simulated
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    WriteTextAtomic(out / "sweep.yaml", sweep.ToYaml())
    results_path = out / RESULTS_FILE
    _CutPartialLine(results_path)
    latest = LatestResults(ReadResults(results_path))
    ids = {run.run_id for run in runs}
    done = {}
    for run_id, record in latest.items():
        if run_id in ids and (record.get("status") == STATUS_OK or
                              not retry_failed):
            done[run_id] = record
    todo = [run for run in runs if run.run_id not in done]
    by_id = {run.run_id: run for run in runs}

    if scheduler is not None:
        backend = "dask"
    elif workers == 0:
        backend = "in-process"
    else:
        backend = "local"
        workers = min(workers or DefaultWorkers(), max(1, len(todo)))
    tasks = []
    for run in todo:
        run_dir = (str((out / "runs" / run.run_id).resolve())
                   if sweep.save_runs else None)
        tasks.append({"run_id": run.run_id, "run_fn": run_fn,
                      "scenario_yaml": run.scenario_yaml,
                      "run_dir": run_dir,
                      "name": f"{sweep.name}[{run.index}]"})
    from tqdm import tqdm
    counts = {"failures": sum(not r["success"] for r in done.values()),
              "errors": sum(r["status"] != STATUS_OK for r in done.values())}
    bar = tqdm(total=len(runs), initial=len(done), desc=sweep.name,
               unit="run", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)
    bar.set_postfix(counts, refresh=False)
    new = {}
    try:
        if not tasks:
            outcomes = iter(())
        elif backend == "dask":
            outcomes = _DaskOutcomes(tasks, scheduler)
        elif backend == "in-process":
            outcomes = _InProcessOutcomes(tasks)
        else:
            outcomes = _LocalOutcomes(tasks, workers, start_method,
                                      sweep.timeout_s,
                                      str((out / "workers.log").resolve()))
        try:
            for task, outcome in outcomes:
                record = _Record(sweep, by_id[task["run_id"]], outcome,
                                 backend, task["run_dir"])
                AppendResult(results_path, record)
                new[record["run_id"]] = record
                counts["failures"] += not record["success"]
                counts["errors"] += record["status"] != STATUS_OK
                bar.set_postfix(counts, refresh=False)
                bar.update(1)
        finally:
            close = getattr(outcomes, "close", None)
            if close is not None:
                close()
    finally:
        bar.close()
        results = []
        for run in runs:
            record = new.get(run.run_id) or done.get(run.run_id)
            if record is not None:  # (the index in this sweep)
                results.append(dict(record, index=run.index))
        if summarize:
            try:
                SummarizeSweep(results, out, sweep)
            except Exception as e:  # never hide the sweep's own error
                warnings.warn(f"could not write the sweep summary: "
                              f"{_OneLine(e)}")
    return results


# ----------------------------------------------------------------------------
# Summaries and heat maps.

def _Fmt(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (dict, list)):
        return json.dumps(value, separators=(",", ":"))
    return str(value)


def _FmtPoint(point) -> str:
    return "{" + ", ".join(f"{k}: {_Fmt(v)}" for k, v in point.items()) + "}"


def _IsNumber(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _SortKey(value):
    if value is None:
        return (0, 0, "")
    if isinstance(value, bool):
        return (1, int(value), "")
    if _IsNumber(value):
        return (2, value, "")
    if isinstance(value, str):
        return (3, 0, value)
    return (4, 0, json.dumps(value, sort_keys=True))


def _Categories(values, bounds=None):
    """(labels in order, value -> label) for a field's values: the distinct
    values, or for many distinct numbers, equal-width bins over ``bounds``
    (the declared range, if any) or the values' range."""
    distinct = {}
    for value in values:
        distinct.setdefault(_Fmt(value), value)
    numbers = [v for v in distinct.values() if _IsNumber(v)]
    if len(distinct) > _MAX_CATEGORIES and len(numbers) == len(distinct):
        lo, hi = bounds if bounds else (min(numbers), max(numbers))
        edges = [lo + (hi - lo) * i / _BINS for i in range(_BINS + 1)]
        labels = [f"[{edges[i]:.3g}, {edges[i + 1]:.3g}"
                  f"{']' if i == _BINS - 1 else ')'}" for i in range(_BINS)]

        def Bin(value):
            i = int((value - lo) / (hi - lo) * _BINS) if hi > lo else 0
            return labels[min(max(i, 0), _BINS - 1)]
        return labels, Bin
    ordered = sorted(distinct.values(), key=_SortKey)
    return [_Fmt(v) for v in ordered], _Fmt


class _Tally:
    def __init__(self):
        self.runs = self.ok = self.successes = 0

    def Add(self, record):
        self.runs += 1
        self.ok += record.get("status") == STATUS_OK
        self.successes += bool(record.get("success"))

    @property
    def errors(self):
        return self.runs - self.ok

    @property
    def rate(self):
        return self.successes / self.ok if self.ok else None

    def Cell(self) -> str:
        if not self.runs:
            return "–"
        text = (f"{100 * self.rate:.0f}% ({self.successes}/{self.ok})"
                if self.ok else "n/a")
        return text + (f" +{self.errors} err" if self.errors else "")

    def ToData(self):
        """Plain data for JSON/YAML."""
        return {"runs": self.runs, "completed": self.ok,
                "successes": self.successes, "errors": self.errors,
                "success_rate": self.rate}


def _Dedupe(results):
    return list(LatestResults(r for r in results if "run_id" in r).values())


def _SafeName(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9]+", "_", path).strip("_")


def _Grid(results, x_field, y_field, bounds=None):
    """(x labels, y labels, {(x, y): _Tally})."""
    bounds = bounds or {}
    xs = [r["point"].get(x_field) for r in results]
    x_labels, x_key = _Categories(xs, bounds.get(x_field))
    if y_field is None:
        y_labels, y_key = ["all"], (lambda value: "all")
    else:
        y_labels, y_key = _Categories((r["point"].get(y_field)
                                       for r in results),
                                      bounds.get(y_field))
    cells = {(x, y): _Tally() for x in x_labels for y in y_labels}
    for r in results:
        cells[(x_key(r["point"].get(x_field)),
               y_key(r["point"].get(y_field) if y_field else None))].Add(r)
    return x_labels, y_labels, cells


def PlotSuccessHeatMap(results, x_field: str, y_field: typing.Optional[str],
                       path, title: str = "",
                       bounds: typing.Optional[dict] = None) -> Path:
    """A heat map of the success rate over two swept fields (one with
    ``y_field=None``), each cell annotated with the rate and
    successes/completed runs (and errors); cells with no completed run are
    gray. Drawn with matplotlib's Agg canvas (no pyplot, no backend change).

    ``bounds`` maps a field to its (lo, hi) range, for binning many distinct
    numbers (e.g. random uniform values) in equal bins over that range.
    """
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    results = [r for r in _Dedupe(results) if x_field in r.get("point", {})]
    x_labels, y_labels, cells = _Grid(results, x_field, y_field, bounds)
    nx, ny = len(x_labels), len(y_labels)
    rates = np.full((ny, nx), np.nan)
    for (x, y), tally in cells.items():
        if tally.rate is not None:
            rates[y_labels.index(y), x_labels.index(x)] = tally.rate
    fig = Figure(figsize=(min(18.0, max(5.5, 1.0 * nx + 2.8)),
                          min(14.0, max(3.2, 0.7 * ny + 2.0))))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    import matplotlib
    cmap = matplotlib.colormaps["RdYlGn"].with_extremes(bad="0.85")
    image = ax.imshow(np.ma.masked_invalid(rates), cmap=cmap, vmin=0.0,
                      vmax=1.0, origin="lower", aspect="auto")
    colorbar = fig.colorbar(image, ax=ax, fraction=0.046, pad=0.03)
    colorbar.set_label("success rate")
    if nx * ny <= 400:
        size = 9 if nx <= 10 else 7
        for (x, y), tally in cells.items():
            j, i = x_labels.index(x), y_labels.index(y)
            if not tally.runs:
                text = ""
            elif tally.ok:
                text = f"{100 * tally.rate:.0f}%\n{tally.successes}/{tally.ok}"
            else:
                text = "n/a"
            if tally.errors:
                text += f"\n+{tally.errors} err"
            rgba = cmap(rates[i, j]) if not np.isnan(rates[i, j]) else \
                (0.85, 0.85, 0.85, 1)
            luminance = 0.299 * rgba[0] + 0.587 * rgba[1] + 0.114 * rgba[2]
            ax.text(j, i, text, ha="center", va="center", fontsize=size,
                    color="black" if luminance > 0.5 else "white")
    ax.set_xticks(range(nx))
    if nx > 8 or max(map(len, x_labels)) * nx > 60:
        ax.set_xticklabels(x_labels, rotation=30, ha="right",
                           rotation_mode="anchor")
    else:
        ax.set_xticklabels(x_labels)
    ax.set_yticks(range(ny))
    ax.set_yticklabels(y_labels)
    ax.set_xlabel(x_field)
    ax.set_ylabel(y_field or "")
    completed = sum(t.ok for t in cells.values())
    successes = sum(t.successes for t in cells.values())
    ax.set_title(f"{title or 'success rate'}\n{successes}/{completed} "
                 f"completed runs succeeded"
                 + (f", {len(results) - completed} error"
                    f"{'s' if len(results) - completed > 1 else ''}"
                    if len(results) > completed else ""), fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    return path


def _ReasonPattern(reason: str) -> str:
    return re.sub(r"-?\d+(\.\d+)?(e-?\d+)?", "#", reason)


def _MdCell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def SummarizeSweep(results, out_dir, sweep: typing.Optional[Sweep] = None,
                   axes: typing.Optional[typing.List[str]] = None) -> dict:
    """Writes ``summary.md``, ``summary.json`` and the heat maps.

    Args:
        results: Run records (``RunSweep``'s return value, or
            ``ReadResults``); the last record of a run id wins.
        out_dir: Where to write.
        sweep: The sweep (its description, fields, axes and run count);
            without it, the fields are the records' point keys.
        axes: Heat-map axes (default ``sweep.axes`` or the first two
            fields).

    Returns:
        The statistics written to ``summary.json``, with the file paths.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    results = _Dedupe(results)
    results.sort(key=lambda r: (r.get("index", 0), r["run_id"]))
    if sweep is not None:
        fields = sweep.field_paths
    else:
        fields = []
        for r in results:
            fields += [k for k in r.get("point", {}) if k not in fields]
    axes = list(axes or (sweep.axes if sweep is not None else fields[:2]))
    for axis in axes:
        if axis not in fields:
            raise ValueError(f"axes: {axis!r} is not a swept field; the "
                             f"fields are {fields}")
    bounds = {f.path: (f.low, f.high) for f in (sweep.fields if sweep
                                                  else ())
              if f.kind in ("uniform", "integers")}
    total = _Tally()
    status_counts = {STATUS_OK: 0, STATUS_FAILED: 0, STATUS_CRASHED: 0}
    for r in results:
        total.Add(r)
        status_counts[r.get("status")] = status_counts.get(
            r.get("status"), 0) + 1
    planned = len(sweep.Points()) if sweep is not None else len(results)
    pending = max(0, planned - len(results))
    per_field = {}
    for field in fields:
        labels, key = _Categories((r["point"].get(field) for r in results),
                                  bounds.get(field))
        tallies = {label: _Tally() for label in labels}
        for r in results:
            tallies[key(r["point"].get(field))].Add(r)
        per_field[field] = tallies
    reasons = {}
    for r in results:
        if r.get("status") == STATUS_OK and not r.get("success"):
            pattern = _ReasonPattern(str(r.get("failure_reason")))
            reasons[pattern] = reasons.get(pattern, 0) + 1
    errored = [r for r in results if r.get("status") != STATUS_OK]
    walls = sorted(r["wall_time_s"] for r in results
                   if isinstance(r.get("wall_time_s"), (int, float)))
    hosts = sorted({str(r.get("host")) for r in results if r.get("host")})

    heatmaps = []
    name = sweep.name if sweep is not None else out.name
    if axes and results:
        pairs = [tuple(axes) if len(axes) == 2 else (axes[0], None)]
        if 3 <= len(fields) <= 4:
            pairs += [p for p in itertools.combinations(fields, 2)
                      if set(p) != set(pairs[0])]
        for n, (x, y) in enumerate(pairs):
            file = out / ("heatmap.png" if n == 0 else
                          f"heatmap_{_SafeName(x)}_vs_{_SafeName(y)}.png")
            others = [f for f in fields if f not in (x, y)]
            title = f"{name}: success rate" + (
                f" (over all {', '.join(others)})" if others else "")
            PlotSuccessHeatMap(results, x, y, file, title, bounds)
            heatmaps.append({"x": x, "y": y, "path": str(file)})

    lines = [f"# Sweep `{name}`", ""]
    if sweep is not None and sweep.description:
        lines += [sweep.description, ""]
    if sweep is not None:
        lines += [f"* source: `{sweep.source}`" if sweep.source else
                  "* source: (in memory)",
                  f"* base scenario: `{sweep.base_scenario or '(defaults)'}`"
                  + (f" from `{sweep.base_scenario_file}`"
                     if sweep.base_scenario_file else ""),
                  f"* overrides: `{json.dumps(_JsonSafe(sweep.overrides))}`",
                  f"* mode: {sweep.mode}" + (
                      f" ({sweep.samples} samples, seed {sweep.seed})"
                      if sweep.mode == "random" else
                      f" ({planned} combinations)"),
                  "* fields:"]
        lines += [f"  * `{f.path}`: {f.Describe()}" for f in sweep.fields]
    lines += [f"* written: {_Now()}", "", "## Counts", ""]
    rate = total.rate
    lines += [
        f"* runs recorded: {len(results)} of {planned}"
        + (f" ({pending} not run yet)" if pending else ""),
        f"* completed (status ok): {status_counts[STATUS_OK]}; failed "
        f"(exception): {status_counts[STATUS_FAILED]}; crashed (worker "
        f"died or timed out): {status_counts[STATUS_CRASHED]}",
        "* **success rate: " + (f"{100 * rate:.1f}% ({total.successes}/"
                                 f"{total.ok} completed runs)**"
                                 if rate is not None else "n/a**"),
    ]
    if walls:
        lines.append(f"* run wall time: median {walls[len(walls) // 2]:.1f}"
                     f" s, total {sum(walls):.0f} s"
                     + (f", hosts: {', '.join(hosts)}" if hosts else ""))
    lines += ["", "Success rates are over the completed runs; errors (failed"
              " or crashed runs) are counted separately.", ""]
    if axes and results:
        x, y = (axes + [None])[:2]
        x_labels, y_labels, cells = _Grid(results, x, y, bounds)
        lines += [f"## `{y}` (rows) × `{x}` (columns)" if y else
                  f"## `{x}`", ""]
        lines += ["![success rate](heatmap.png)", ""]
        corner = f"{y} \\ {x}" if y else x
        lines.append("| " + " | ".join([_MdCell(corner)] + [
            _MdCell(label) for label in x_labels]) + " |")
        lines.append("|" + "---|" * (len(x_labels) + 1))
        for yl in reversed(y_labels):
            lines.append("| " + " | ".join(
                [f"**{_MdCell(yl)}**"] + [cells[(xl, yl)].Cell()
                                          for xl in x_labels]) + " |")
        lines.append("")
    lines += ["## Success rate per value", ""]
    for field, tallies in per_field.items():
        lines += [f"### `{field}`", "",
                  "| value | runs | successes | success rate | errors |",
                  "|---|---|---|---|---|"]
        for label, t in tallies.items():
            lines.append(f"| {_MdCell(label)} | {t.runs} | {t.successes} | "
                         + (f"{100 * t.rate:.0f}%" if t.rate is not None
                            else "n/a") + f" | {t.errors} |")
        lines.append("")
    if len(heatmaps) > 1:
        lines += ["## Other heat maps", ""]
        lines += [f"* `{h['y']}` × `{h['x']}`: "
                  f"[{Path(h['path']).name}]({Path(h['path']).name})"
                  for h in heatmaps[1:]]
        lines.append("")
    if reasons:
        lines += ["## Why completed runs failed", "",
                  "| reason (numbers as #) | runs |", "|---|---|"]
        for reason, count in sorted(reasons.items(),
                                    key=lambda kv: -kv[1])[:10]:
            lines.append(f"| {_MdCell(reason)} | {count} |")
        lines.append("")
    if errored:
        lines += ["## Errors (failed or crashed runs)", ""]
        for r in errored[:20]:
            lines.append(f"* `{r['run_id']}` {_FmtPoint(r.get('point', {}))}"
                         f": {r.get('status')}: {r.get('error')}")
        if len(errored) > 20:
            lines.append(f"* ... and {len(errored) - 20} more (see "
                         f"{RESULTS_FILE})")
        lines += ["", "Worker output is in `workers.log` (local pool)."
                  " Rerun with `--retry-failed` to run these again.", ""]
    WriteTextAtomic(out / SUMMARY_FILE, "\n".join(lines))
    stats = {
        "sweep": name,
        "runs_planned": planned,
        "runs_recorded": len(results),
        "runs_pending": pending,
        "status_counts": status_counts,
        "overall": total.ToData(),
        "per_field": {field: {label: t.ToData() for label, t in
                              tallies.items()}
                      for field, tallies in per_field.items()},
        "failure_reasons": reasons,
        "errors": [{"run_id": r["run_id"], "point": r.get("point"),
                    "status": r.get("status"), "error": r.get("error")}
                   for r in errored],
        "heatmaps": heatmaps,
        "summary_md": str(out / SUMMARY_FILE),
    }
    WriteJsonAtomic(out / "summary.json", stats)
    stats["summary_json"] = str(out / "summary.json")
    return stats


# ----------------------------------------------------------------------------
# Command line.

def AddSweepParser(subparsers) -> None:
    """Adds ``cpg-drake sweep`` to an argparse subparsers object."""
    p = subparsers.add_parser(
        "sweep", help="run a grid or random sample of scenarios",
        description="Runs a sweep file (see models/sweeps/ and the "
                    "cpg_drake.studies.sweep.runner docstring): appends one line per run "
                    "to DIR/results.jsonl (rerun to resume), writes "
                    "DIR/summary.md and heat maps.")
    p.add_argument("sweep_file", metavar="SWEEP.yaml",
                   help="the sweep file")
    p.add_argument("--workers", type=int,
                   help="local worker processes (default: the CPU count; 0:"
                        " in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler, e.g. tcp://host:8786 "
                        "(needs the dask extra)")
    p.add_argument("--out", metavar="DIR",
                   help="output directory (default out/sweeps/<name>)")
    p.add_argument("--overrides", metavar="YAML",
                   help="YAML merged into the sweep's overrides, e.g. "
                        "'{duration_s: 0.5}' for a quick check")
    p.add_argument("--retry-failed", action="store_true",
                   help="run failed and crashed runs again")
    p.add_argument("--dry-run", action="store_true",
                   help="resolve and validate every run, list them, run "
                        "nothing")
    p.add_argument("--summary-only", action="store_true",
                   help="rewrite the summary and heat maps from "
                        "results.jsonl, run nothing")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress bar")
    p.set_defaults(func=_SweepCommand)


def _SweepCommand(args) -> int:
    sweep = LoadSweep(args.sweep_file)
    if args.overrides:
        try:
            extra = yaml.load(args.overrides, Loader=_Loader)
        except yaml.YAMLError as e:
            raise ValueError(f"--overrides is not valid YAML: "
                             f"{str(e).splitlines()[0]}") from None
        if not isinstance(extra, dict):
            raise ValueError(f"--overrides must be a YAML mapping, got "
                             f"{args.overrides!r}")
        MergeInto(sweep.overrides, extra)
    if args.workers is not None and args.workers < 0:
        raise ValueError(f"--workers must be >= 0, got {args.workers}")
    if args.workers is not None and args.scheduler:
        raise ValueError("use --workers (local pool) or --scheduler (Dask), "
                         "not both")
    out = Path(args.out or Path("out") / "sweeps" / _SafeName(sweep.name))
    if args.dry_run:
        runs = sweep.Runs()
        print(f"{sweep.name}: {len(runs)} runs, all valid")
        for run in runs[:20]:
            print(f"  {run.index:4d} {run.run_id} {_FmtPoint(run.point)}")
        if len(runs) > 20:
            print(f"  ... and {len(runs) - 20} more")
        return 0
    if args.summary_only:
        ids = {run.run_id for run in sweep.Runs()}
        results = [r for r in LatestResults(ReadResults(
            out / RESULTS_FILE)).values() if r["run_id"] in ids]
        stats = SummarizeSweep(results, out, sweep)
        print(f"wrote {stats['summary_md']} ({len(results)} runs)")
        return 0
    try:
        results = RunSweep(sweep, out, workers=args.workers,
                           scheduler=args.scheduler,
                           progress=not args.no_progress,
                           retry_failed=args.retry_failed)
    except KeyboardInterrupt:
        recorded = len(ReadResults(out / RESULTS_FILE))
        print(f"cpg-drake sweep: interrupted; {recorded} records in "
              f"{out / RESULTS_FILE}; run the same command again to resume",
              file=sys.stderr)
        return _EXIT_INTERRUPTED
    ok = [r for r in results if r["status"] == STATUS_OK]
    successes = sum(r["success"] for r in ok)
    errors = len(results) - len(ok)
    rate = f"{100 * successes / len(ok):.1f}%" if ok else "n/a"
    print(f"{sweep.name}: {len(results)} runs; {successes}/{len(ok)} "
          f"completed runs succeeded ({rate}); {errors} errors")
    print(f"  wrote {out / SUMMARY_FILE}, {out / 'heatmap.png'} and "
          f"{out / RESULTS_FILE}")
    return _EXIT_RUN_ERRORS if errors else 0
