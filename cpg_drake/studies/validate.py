"""Robustness suites: scenario distributions with a tuning and a validation
split, run through the sweep runner, and their report (success rates with
95% Wilson score intervals, per-factor breakdowns, heat maps, failure
reasons, the scenario of every failure, and the runs that flipped against a
baseline). ``cpg-drake validate`` runs them; ``tune`` scores its trials on
the tuning split and its result on the validation split.

    cpg-drake validate                        # every shipped suite
    cpg-drake validate rock_bars push:sides --workers 2
    cpg-drake validate --overrides out/tune/reflex_gains/best.yaml \\
        --compare out/validate

Suite file format
-----------------
A suite describes distributions of scenarios, not instances. A YAML
mapping (``models/suites/*.yaml``)::

    name: rock_bars                  # optional; default: the file's stem
    description: "..."               # optional
    base_scenario: rock_bars         # optional; a named scenario (each set
                                     #   may name its own)
    base_scenario_file: FILE.yaml    # optional; where the base scenarios
                                     #   live (relative to the suite file)
    presets: [next]                  # optional; shipped presets
                                     #   (models/presets/) merged, in
                                     #   order, under the overrides
    overrides: {duration_s: 14}      # optional; YAML merged into every run
    timeout_s: 900                   # optional; wall-clock limit of a run
    samples: {tuning: 8, validation: 32}
                                     # optional; the default runs per split
    splits:                          # required: exactly these two
      tuning:
        seed: 1101                   # the split's sampling seed
        fields:                      # optional; drawn in every set of the
          terrain.seed: {integers: [10000, 19999]}   # split, before the
      validation:                                    # set's own fields
        seed: 2202
        fields:
          terrain.seed: {integers: [20000, 29999]}
    sets:                            # at least one; name -> set
      bars_2_6:
        description: "..."           # optional
        base_scenario: rock_bars     # optional; default the suite's
        overrides: {cpg: {step_height_m: 0.12}}     # optional; after the
                                                    #   suite's overrides
        fields:                      # the sweep format's random-mode
          terrain.bar_height_max_m: {uniform: [0.04, 0.06]}   # fields:
          speed_mps: {uniform: [0.8, 1.0]}    # uniform, integers, choice
        samples: {tuning: 16, validation: 50}  # runs per split (required
                                               #   here or at the top)
        axes: [terrain.bar_height_max_m, speed_mps]   # optional; heat map
                                     #   x and y (default: the first two
                                     #   of the set's fields)
        heatmaps: [[speed_mps, terrain.bar_height_max_m]]  # optional; more
        bins: 4                      # optional; numeric factors in this
                                     #   many equal bins over their range
                                     #   (or a mapping field -> bins;
                                     #   default 4)

Each set of each split is a random-mode sweep (``sweep.spec``): the base
scenario, the suite's then the set's overrides, then the split's fields
and the set's fields drawn one run after another with the seed
``SplitSetSeed(split seed, set name)`` (the first 8 hex digits of the
SHA-256 of ``"<split seed>:<set name>"``). So the same suite always gives
the same runs, a larger ``samples`` (or ``--limit``) keeps the first ones,
and the two splits are drawn from different seeds.

The splits are disjoint by construction: their seeds differ, and a split
field (a seed-valued field such as ``terrain.seed``) must be drawn in both
splits from disjoint ranges (``integers`` or ``uniform``) or disjoint
``choice`` lists, so no layout can be in both. ``SplitOverlap`` checks
that no resolved scenario is in both splits (the shipped suites are tested
so).

Outputs (DIR, default ``out/validate``; ``DefaultValidateDir``)
-------------------------------------------------------------
* ``runs/<suite>/<set>/``: each set's sweep directory (``results.jsonl``,
  resumable; ``sweep.yaml``; ``workers.log``);
* ``report.md`` and ``report.json``: per suite and set the success rate
  over the completed runs with its count and 95% Wilson score interval,
  the mean run score (``RunScore``), per-factor tables (numeric factors
  binned), the failure reasons grouped by pattern (numbers masked) and
  every failure with the file that reproduces it; with a baseline, the
  runs that flipped (``CompareReports``);
* ``figures/``: ``success_rates.png`` (every set with its interval) and
  the heat maps of each set's factor pairs;
* ``failures/<suite>/<set>/<sample>-<run_id>.yaml``: the scenario of each
  failed or errored run; ``cpg-drake run --scenario-text "$(cat FILE)"``
  reruns it.
"""

import copy
import dataclasses
import hashlib
import json
import math
import shutil
import sys
import typing
import warnings
from pathlib import Path

import yaml

from cpg_drake.io import ReadJson, ReadText, WriteJsonAtomic, WriteTextAtomic
from cpg_drake.resources import LoadPreset
from cpg_drake.simulation.fields import MergeInto, ParseFieldPath
from cpg_drake.studies.sweep.report import (Categories, PlotSuccessHeatMap,
                                            ReasonPattern)
from cpg_drake.studies.sweep.results import IsoTime, STATUS_OK
from cpg_drake.studies.sweep.spec import (FormatPoint, JsonSafe, ParseSweep,
                                          ReadMapping, SafeName, Sweep,
                                          SweepField)

SPLITS = ("tuning", "validation")
DEFAULT_SPLIT = "validation"
REPORT_MD = "report.md"
REPORT_JSON = "report.json"
DEFAULT_BINS = 4
# z of a two-sided 95% interval: the 0.975 quantile of the standard normal.
Z95 = 1.959963984540054
# Score of one run (RunScore): weights of success, progress and tilt margin.
DEFAULT_SCORE_WEIGHTS = {"success": 1.0, "progress": 0.5, "tilt": 0.5}

_SUITE_KEYS = ("name", "description", "base_scenario", "base_scenario_file",
               "presets", "overrides", "timeout_s", "samples", "splits",
               "sets")
_SPLIT_KEYS = ("seed", "fields")
_SET_KEYS = ("description", "base_scenario", "overrides", "fields",
             "samples", "axes", "heatmaps", "bins")
_MAX_LISTED_FAILURES = 25

_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


# ----------------------------------------------------------------------------
# Statistics.

def SignTest(gained: int, lost: int) -> float:
    """The two-sided exact sign test of paired runs: the chance, were a
    change without effect (each flip a fair coin), of a split at least as
    uneven as ``gained`` against ``lost`` (runs that flipped to success
    and to failure; the runs that did not flip say nothing about it).

    p = min(1, 2 Σ_{k ≤ min(g, l)} C(n, k) / 2ⁿ), n = g + l; 1 for n = 0.
    10 gained against 1 lost gives 0.0117.
    """
    if gained < 0 or lost < 0:
        raise ValueError(f"gained and lost must be >= 0, got {gained} and "
                         f"{lost}")
    n = gained + lost
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, k) for k in range(min(gained, lost) + 1))
    return min(1.0, 2.0 * tail / 2.0 ** n)


def WilsonInterval(successes: int, n: int, z: float = Z95
                   ) -> typing.Optional[typing.Tuple[float, float]]:
    """The Wilson score interval of a success rate: ``successes`` of ``n``
    trials, ``z`` = 1.96 for 95%; None for n = 0.

    (p + z²/2n ± z √(p(1-p)/n + z²/4n²)) / (1 + z²/n), p = successes/n.
    Unlike p ± z √(p(1-p)/n), it stays inside [0, 1] and is not empty at
    0/n or n/n: 0/10 gives [0, 0.278], 10/10 [0.722, 1].
    """
    if n <= 0:
        return None
    if not 0 <= successes <= n:
        raise ValueError(f"successes must be in [0, n], got {successes} of "
                         f"{n}")
    p = successes / n
    z2 = z * z
    denominator = 1.0 + z2 / n
    center = (p + z2 / (2 * n)) / denominator
    half = z * math.sqrt(p * (1 - p) / n + z2 / (4 * n * n)) / denominator
    # At 0/n and n/n the bound is 0 or 1 exactly (not 1 - 1e-16).
    lo = 0.0 if successes == 0 else max(0.0, center - half)
    hi = 1.0 if successes == n else min(1.0, center + half)
    return lo, hi


def RunScore(record: dict, weights: typing.Optional[dict] = None) -> float:
    """The continuous score of one run, in [0, 1] (``tune``'s objective is
    its mean): the weighted mean of

    * success: 1 if the run succeeded, else 0;
    * progress: the progress ratio clipped to [0, 1];
    * tilt: the margin to the fall limit, 1 - max(max |roll|, max |pitch|)
      / ``fall.max_tilt_deg`` clipped to [0, 1];

    with ``weights`` (default ``DEFAULT_SCORE_WEIGHTS``: 1, 0.5, 0.5). A run
    that did not complete (failed or crashed) scores 0; a missing progress
    ratio or attitude (not measured) counts 0.
    """
    weights = dict(DEFAULT_SCORE_WEIGHTS if weights is None else weights)
    total = sum(weights.values())
    if record.get("status") != STATUS_OK or total <= 0:
        return 0.0
    metrics = record.get("metrics") or {}
    progress = metrics.get("progress_ratio")
    progress = min(1.0, max(0.0, progress)) if isinstance(
        progress, (int, float)) and math.isfinite(progress) else 0.0
    angles = [metrics.get("max_abs_roll_deg"), metrics.get("max_abs_pitch_deg")]
    angles = [abs(a) for a in angles if isinstance(a, (int, float))
              and math.isfinite(a)]
    limit = _FallLimit(record)
    tilt = min(1.0, max(0.0, 1.0 - max(angles) / limit)) if angles else 0.0
    parts = {"success": 1.0 if record.get("success") else 0.0,
             "progress": progress, "tilt": tilt}
    return sum(weights.get(k, 0.0) * v for k, v in parts.items()) / total


def _FallLimit(record: dict) -> float:
    text = record.get("scenario_yaml")
    if text:
        try:
            limit = (yaml.load(text, Loader=_Loader).get("fall") or {}).get(
                "max_tilt_deg")
            if isinstance(limit, (int, float)) and limit > 0:
                return float(limit)
        except (yaml.YAMLError, AttributeError):
            pass
    return 45.0


def CheckScoreWeights(weights, what: str = "weights") -> dict:
    """Validates score weights (a mapping of success, progress, tilt to
    numbers >= 0, not all 0); returns them with the defaults filled in."""
    if weights is None:
        return dict(DEFAULT_SCORE_WEIGHTS)
    if not isinstance(weights, dict):
        raise ValueError(f"{what} must be a mapping of "
                         f"{list(DEFAULT_SCORE_WEIGHTS)} to numbers, got "
                         f"{weights!r}")
    unknown = [k for k in weights if k not in DEFAULT_SCORE_WEIGHTS]
    if unknown:
        raise ValueError(f"{what}: unknown key(s) {unknown}; the keys are "
                         f"{list(DEFAULT_SCORE_WEIGHTS)}")
    result = dict(DEFAULT_SCORE_WEIGHTS)
    for key, value in weights.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) \
                or not math.isfinite(value) or value < 0:
            raise ValueError(f"{what}: {key} must be a number >= 0, got "
                             f"{value!r}")
        result[key] = float(value)
    if sum(result.values()) <= 0:
        raise ValueError(f"{what}: at least one weight must be > 0")
    return result


class Tally:
    """Counts of a group of runs: runs, completed (status ok), successes,
    errors (failed or crashed), and the sum of their scores."""

    def __init__(self):
        self.runs = self.completed = self.successes = 0
        self.score_sum = 0.0

    def Add(self, record: dict, score: float = 0.0) -> None:
        """Counts one run record with its score."""
        self.runs += 1
        self.completed += record.get("status") == STATUS_OK
        self.successes += bool(record.get("success"))
        self.score_sum += score

    @property
    def errors(self) -> int:
        """Runs that did not complete (failed or crashed)."""
        return self.runs - self.completed

    @property
    def rate(self) -> typing.Optional[float]:
        """Successes over completed runs (None without any)."""
        return self.successes / self.completed if self.completed else None

    @property
    def interval(self) -> typing.Optional[typing.Tuple[float, float]]:
        """The 95% Wilson score interval of ``rate``."""
        return WilsonInterval(self.successes, self.completed)

    @property
    def score(self) -> typing.Optional[float]:
        """The mean run score over every run (errors score 0)."""
        return self.score_sum / self.runs if self.runs else None

    def ToData(self) -> dict:
        """Plain data for JSON."""
        return {"runs": self.runs, "completed": self.completed,
                "successes": self.successes, "errors": self.errors,
                "success_rate": self.rate,
                "wilson95": list(self.interval) if self.interval else None,
                "score": self.score}


def FormatRate(data: dict) -> str:
    """``94.0% (47/50) [83.8, 97.9]`` from ``Tally.ToData`` data."""
    if not data.get("completed"):
        return "n/a"
    lo, hi = data["wilson95"]
    return (f"{100 * data['success_rate']:.1f}% ({data['successes']}/"
            f"{data['completed']}) [{100 * lo:.1f}, {100 * hi:.1f}]")


# ----------------------------------------------------------------------------
# Suite files.

@dataclasses.dataclass
class SuiteSplit:
    """One split of a suite.

    Attributes:
        name: ``tuning`` or ``validation``.
        seed: The split's sampling seed.
        fields: Field path -> spec (sweep random-mode format), drawn in
            every set of the split before the set's own fields.
    """

    name: str
    seed: int
    fields: dict = dataclasses.field(default_factory=dict)


@dataclasses.dataclass
class SuiteSet:
    """One set of a suite (see the module docstring).

    Attributes:
        name: The set's name (letters, digits, ``_``).
        description: One line.
        base_scenario: The named scenario it starts from.
        overrides: YAML merged after the suite's overrides.
        fields: Field path -> spec (sweep random-mode format).
        samples: Split name -> runs.
        axes: The heat map's x and y (one or two of ``fields``).
        heatmaps: More (x, y) pairs to draw.
        bins: Field path -> bins of numeric factors.
    """

    name: str
    description: str
    base_scenario: typing.Optional[str]
    overrides: dict
    fields: dict
    samples: dict
    axes: typing.List[str]
    heatmaps: typing.List[typing.Tuple[str, typing.Optional[str]]]
    bins: dict


@dataclasses.dataclass
class Suite:
    """A parsed suite file (see the module docstring for the format)."""

    name: str
    splits: typing.Dict[str, SuiteSplit]
    sets: typing.Dict[str, SuiteSet]
    description: str = ""
    base_scenario_file: typing.Optional[str] = None
    overrides: dict = dataclasses.field(default_factory=dict)
    timeout_s: typing.Optional[float] = None
    source: typing.Optional[str] = None

    def SplitFieldPaths(self) -> typing.List[str]:
        """The fields every split draws (seed-valued ones, e.g.
        ``terrain.seed``): layouts, not factors."""
        return list(self.splits[SPLITS[0]].fields)

    def SetSweep(self, set_name: str, split: str = DEFAULT_SPLIT,
                 limit: typing.Optional[int] = None,
                 extra_overrides: typing.Optional[dict] = None) -> Sweep:
        """The sweep of one set in one split: its runs are the first
        ``limit`` (default all) samples, with ``extra_overrides`` (e.g. a
        tuned parameter file) merged after the suite's and the set's.

        Raises:
            ValueError: an unknown set or split, or a bad limit.
        """
        s = self.Set(set_name)
        if split not in self.splits:
            raise ValueError(f"unknown split {split!r}; the splits are "
                             f"{list(SPLITS)}")
        samples = s.samples[split]
        if limit is not None:
            if isinstance(limit, bool) or not isinstance(limit, int) or \
                    limit < 1:
                raise ValueError(f"limit must be an integer >= 1, got "
                                 f"{limit!r}")
            samples = min(samples, limit)
        overrides = copy.deepcopy(self.overrides)
        MergeInto(overrides, s.overrides)
        if extra_overrides:
            MergeInto(overrides, extra_overrides)
        fields = dict(self.splits[split].fields)
        fields.update(s.fields)
        data = {"name": f"{self.name}-{s.name}-{split}",
                "description": s.description or f"{self.name}: {s.name}",
                "overrides": overrides, "mode": "random",
                "fields": copy.deepcopy(fields), "samples": samples,
                "seed": SplitSetSeed(self.splits[split].seed, s.name),
                "axes": list(s.axes or list(fields)[:1]),
                "save_runs": False}
        if s.base_scenario is not None:
            data["base_scenario"] = s.base_scenario
            if self.base_scenario_file is not None:
                data["base_scenario_file"] = self.base_scenario_file
        if self.timeout_s is not None:
            data["timeout_s"] = self.timeout_s
        try:
            sweep = ParseSweep(data)
        except ValueError as e:
            raise ValueError(f"suite {self.name!r}, set {s.name!r}: {e}"
                             ) from None
        sweep.source = self.source
        return sweep

    def Set(self, set_name: str) -> SuiteSet:
        """The set named ``set_name``.

        Raises:
            ValueError: no such set (naming the sets).
        """
        if set_name not in self.sets:
            raise ValueError(f"suite {self.name!r} has no set {set_name!r}; "
                             f"its sets are {list(self.sets)}")
        return self.sets[set_name]

    def Describe(self, set_name: str,
                 split: str = DEFAULT_SPLIT) -> typing.List[str]:
        """One line per field of a set in a split: ``path: uniform in
        [lo, hi]``."""
        sweep = self.SetSweep(set_name, split, limit=1)
        return [f"{f.path}: {f.Describe()}" for f in sweep.fields]


def SplitSetSeed(split_seed: int, set_name: str) -> int:
    """The sampling seed of one set in one split: the first 8 hex digits
    of the SHA-256 of ``"<split seed>:<set name>"``."""
    digest = hashlib.sha256(f"{split_seed}:{set_name}".encode()).hexdigest()
    return int(digest[:8], 16)


def _Integer(value, what, minimum=None):
    if isinstance(value, bool) or not isinstance(value, int) or (
            minimum is not None and value < minimum):
        bound = f" >= {minimum}" if minimum is not None else ""
        raise ValueError(f"{what} must be an integer{bound}, got {value!r}")
    return value


def _ParseFields(data, what) -> typing.Dict[str, SweepField]:
    """Validates random-mode field specs; path -> SweepField."""
    if not isinstance(data, dict):
        raise ValueError(f"{what} must map field paths to specs such as "
                         f"{{uniform: [lo, hi]}}, got {data!r}")
    if not data:
        return {}
    try:
        sweep = ParseSweep({"fields": data, "mode": "random", "samples": 1})
    except ValueError as e:
        raise ValueError(f"{what}: {e}") from None
    return {f.path: f for f in sweep.fields}


def _Samples(data, what) -> dict:
    if not isinstance(data, dict) or sorted(data) != sorted(SPLITS):
        raise ValueError(f"{what} must give the runs of both splits, e.g. "
                         f"{{tuning: 8, validation: 32}}, got {data!r}")
    return {split: _Integer(data[split], f"{what}.{split}", 1)
            for split in SPLITS}


def _Disjoint(a: SweepField, b: SweepField) -> bool:
    if a.kind in ("integers", "uniform") and b.kind == a.kind:
        return a.high < b.low or b.high < a.low
    if a.kind == "choice" and b.kind == "choice":
        keys = {json.dumps(JsonSafe(v), sort_keys=True) for v in a.values}
        return not keys & {json.dumps(JsonSafe(v), sort_keys=True)
                           for v in b.values}
    return False


def _Overlap(tokens_a, tokens_b) -> bool:
    shorter = min(len(tokens_a), len(tokens_b))
    return tokens_a[:shorter] == tokens_b[:shorter]


def ParseSuite(data, source=None, name: str = None) -> Suite:
    """Parses a suite from a mapping or YAML text (see the module
    docstring). Checks the format, that the splits' seeds differ and that
    their fields are drawn from disjoint ranges; resolving the runs
    (``SetSweep(...).Runs()``) checks the scenarios.

    Raises:
        ValueError: naming the bad key, set or field.
    """
    data = ReadMapping(data, "suite", _SUITE_KEYS)
    suite_name = data.get("name", name or "suite")
    if not isinstance(suite_name, str) or not suite_name.strip() or \
            SafeName(suite_name) != suite_name.strip():
        raise ValueError(f"name must be letters, digits and _, got "
                         f"{suite_name!r}")
    suite_name = suite_name.strip()
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise ValueError(f"overrides must be a mapping of scenario fields, "
                         f"got {overrides!r}")
    presets = data.get("presets") or []
    if not isinstance(presets, list) or not all(
            isinstance(p, str) for p in presets):
        raise ValueError(f"presets must be a list of preset names, got "
                         f"{presets!r}")
    if presets:
        merged = {}
        for preset in presets:
            MergeInto(merged, LoadPreset(preset))
        MergeInto(merged, overrides)
        overrides = merged
    base = data.get("base_scenario")
    if base is not None and not isinstance(base, str):
        raise ValueError(f"base_scenario must be a scenario name, got "
                         f"{base!r}")
    base_file = data.get("base_scenario_file")
    if base_file is not None:
        path = Path(str(base_file))
        if not path.is_absolute() and source is not None:
            path = Path(source).parent / path
        base_file = str(path)
    timeout = data.get("timeout_s")
    if timeout is not None and (isinstance(timeout, bool) or not isinstance(
            timeout, (int, float)) or not timeout > 0):
        raise ValueError(f"timeout_s must be a number > 0 (s), got "
                         f"{timeout!r}")
    default_samples = (_Samples(data["samples"], "samples")
                       if data.get("samples") is not None else None)

    splits_data = data.get("splits")
    if not isinstance(splits_data, dict) or sorted(splits_data) != sorted(
            SPLITS):
        raise ValueError(f"splits must have exactly {list(SPLITS)}, each "
                         f"with its seed, got "
                         f"{list(splits_data) if isinstance(splits_data, dict) else splits_data!r}")
    splits, parsed_fields = {}, {}
    for split in SPLITS:
        entry = splits_data[split]
        what = f"splits.{split}"
        if not isinstance(entry, dict) or "seed" not in entry:
            raise ValueError(f"{what} must be a mapping with a seed, e.g. "
                             f"{{seed: 1}}, got {entry!r}")
        unknown = [k for k in entry if k not in _SPLIT_KEYS]
        if unknown:
            raise ValueError(f"{what}: unknown key(s) {unknown}; the keys "
                             f"are {list(_SPLIT_KEYS)}")
        seed = _Integer(entry["seed"], f"{what}.seed")
        fields = entry.get("fields") or {}
        parsed_fields[split] = _ParseFields(fields, f"{what}.fields")
        splits[split] = SuiteSplit(split, seed, copy.deepcopy(fields))
    if splits["tuning"].seed == splits["validation"].seed:
        raise ValueError(f"the splits must have different seeds, both are "
                         f"{splits['tuning'].seed}")
    a, b = parsed_fields["tuning"], parsed_fields["validation"]
    if set(a) != set(b):
        raise ValueError(f"both splits must draw the same split fields "
                         f"(from disjoint ranges); tuning has {list(a)}, "
                         f"validation {list(b)}")
    for path in a:
        if not _Disjoint(a[path], b[path]):
            raise ValueError(f"splits: {path!r} must be drawn from disjoint "
                             f"ranges in the two splits (integers or "
                             f"uniform ranges that do not meet, or choice "
                             f"lists with no common value), got tuning "
                             f"{a[path].Describe()} and validation "
                             f"{b[path].Describe()}")
    split_tokens = [ParseFieldPath(p) for p in a]

    sets_data = data.get("sets")
    if not isinstance(sets_data, dict) or not sets_data:
        raise ValueError("sets must map at least one set name to its "
                         "fields and samples")
    sets = {}
    for set_name, entry in sets_data.items():
        set_name = str(set_name)
        what = f"sets.{set_name}"
        if SafeName(set_name) != set_name:
            raise ValueError(f"{what}: a set name is letters, digits and _")
        if not isinstance(entry, dict):
            raise ValueError(f"{what} must be a mapping, got {entry!r}")
        unknown = [k for k in entry if k not in _SET_KEYS]
        if unknown:
            raise ValueError(f"{what}: unknown key(s) {unknown}; the keys "
                             f"are {list(_SET_KEYS)}")
        fields = entry.get("fields") or {}
        parsed = _ParseFields(fields, f"{what}.fields")
        for path in parsed:
            if any(_Overlap(ParseFieldPath(path), t) for t in split_tokens):
                raise ValueError(f"{what}.fields: {path!r} is drawn by the "
                                 f"splits already")
        if not parsed and not split_tokens:
            raise ValueError(f"{what}: a set needs fields to draw (or the "
                             f"splits must draw some)")
        if entry.get("samples") is not None:
            samples = _Samples(entry["samples"], f"{what}.samples")
        elif default_samples is not None:
            samples = dict(default_samples)
        else:
            raise ValueError(f"{what}: samples (runs per split) are needed "
                             f"here or at the top of the suite")
        set_overrides = entry.get("overrides") or {}
        if not isinstance(set_overrides, dict):
            raise ValueError(f"{what}.overrides must be a mapping, got "
                             f"{set_overrides!r}")
        set_base = entry.get("base_scenario", base)
        if set_base is not None and not isinstance(set_base, str):
            raise ValueError(f"{what}.base_scenario must be a scenario "
                             f"name, got {set_base!r}")
        names = list(parsed)
        axes = entry.get("axes")
        if axes is None:
            axes = names[:2]
        elif isinstance(axes, str) or not isinstance(axes, list) or \
                not 1 <= len(axes) <= 2 or any(x not in names for x in axes) \
                or len(set(axes)) != len(axes):
            raise ValueError(f"{what}.axes must list one or two of the "
                             f"set's fields {names}, got {axes!r}")
        heatmaps = []
        for pair in entry.get("heatmaps") or []:
            if not isinstance(pair, list) or len(pair) != 2 or \
                    any(x not in names for x in pair) or pair[0] == pair[1]:
                raise ValueError(f"{what}.heatmaps: each entry is [x, y], "
                                 f"two of the set's fields {names}, got "
                                 f"{pair!r}")
            heatmaps.append(tuple(pair))
        bins_data = entry.get("bins", DEFAULT_BINS)
        if isinstance(bins_data, dict):
            bins = {}
            for path, count in bins_data.items():
                if path not in names:
                    raise ValueError(f"{what}.bins: {path!r} is not one of "
                                     f"the set's fields {names}")
                bins[path] = _Integer(count, f"{what}.bins.{path}", 1)
            for path in names:
                bins.setdefault(path, DEFAULT_BINS)
        else:
            count = _Integer(bins_data, f"{what}.bins", 1)
            bins = {path: count for path in names}
        sets[set_name] = SuiteSet(
            name=set_name, description=str(entry.get("description") or ""),
            base_scenario=set_base, overrides=copy.deepcopy(set_overrides),
            fields=copy.deepcopy(fields), samples=samples, axes=list(axes),
            heatmaps=heatmaps, bins=bins)
    suite = Suite(name=suite_name, splits=splits, sets=sets,
                  description=str(data.get("description") or ""),
                  base_scenario_file=base_file,
                  overrides=copy.deepcopy(overrides),
                  timeout_s=float(timeout) if timeout is not None else None,
                  source=str(source) if source is not None else None)
    for set_name in sets:  # the combined sweeps parse (not yet resolved)
        for split in SPLITS:
            suite.SetSweep(set_name, split, limit=1)
    return suite


def LoadSuite(path) -> Suite:
    """Loads a suite file.

    Raises:
        ValueError: missing or not valid, naming the file and the problem.
    """
    path = Path(path)
    text = ReadText(path, "suite file")
    try:
        return ParseSuite(text, source=path, name=path.stem)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def ShippedSuitesDir() -> Path:
    """``models/suites`` (or the installed ``cpg_drake.models/suites``)."""
    from cpg_drake.resources import ModelsDir
    return ModelsDir() / "suites"


def ShippedSuiteNames() -> typing.List[str]:
    """The shipped suites, in name order."""
    return sorted(p.stem for p in ShippedSuitesDir().glob("*.yaml"))


def FindSuite(name_or_path: str) -> Suite:
    """A shipped suite by name (``rock_bars``) or a suite file by path.

    Raises:
        ValueError: neither, naming the shipped suites.
    """
    shipped = ShippedSuitesDir() / f"{name_or_path}.yaml"
    if "/" not in name_or_path and not name_or_path.endswith(
            (".yaml", ".yml")) and shipped.exists():
        return LoadSuite(shipped)
    path = Path(name_or_path)
    if path.exists():
        return LoadSuite(path)
    raise ValueError(f"no suite {name_or_path!r}: not a shipped suite "
                     f"({', '.join(ShippedSuiteNames())}) nor a file")


def ParseSelection(items: typing.Optional[typing.Sequence[str]] = None
                   ) -> typing.List[typing.Tuple[Suite, typing.List[str]]]:
    """``SUITE`` or ``SUITE:SET[,SET...]`` items (default: every shipped
    suite) -> [(suite, set names)], in order, each suite once.

    Raises:
        ValueError: an unknown suite or set.
    """
    items = list(items or ShippedSuiteNames())
    selection, index = [], {}
    for item in items:
        name, _, sets = str(item).partition(":")
        if not name:
            raise ValueError(f"{item!r}: expected SUITE or SUITE:SET[,SET]")
        suite = FindSuite(name)
        wanted = [s for s in sets.split(",") if s] if sets else \
            list(suite.sets)
        for set_name in wanted:
            suite.Set(set_name)  # raises naming the sets
        if suite.name in index:
            chosen = selection[index[suite.name]][1]
            chosen += [s for s in wanted if s not in chosen]
        else:
            index[suite.name] = len(selection)
            selection.append((suite, wanted))
    return selection


def SplitOverlap(suite: Suite, set_name: str,
                 limit: typing.Optional[int] = None) -> dict:
    """What the two splits of a set have in common (both should be
    empty): ``scenarios`` (SHA-256 of resolved scenarios in both) and, per
    split field, ``values`` drawn in both."""
    runs = {split: suite.SetSweep(set_name, split, limit).Runs()
            for split in SPLITS}
    shas = [{r.scenario_sha256 for r in runs[s]} for s in SPLITS]
    values = {}
    for path in suite.SplitFieldPaths():
        drawn = [{json.dumps(JsonSafe(r.point[path])) for r in runs[s]}
                 for s in SPLITS]
        values[path] = sorted(drawn[0] & drawn[1])
    return {"scenarios": sorted(shas[0] & shas[1]), "values": values}


def OverlappingOverrides(overrides: dict, sweep: Sweep) -> typing.List[str]:
    """The sampled fields of ``sweep`` that ``overrides`` also sets, or
    sets a part of (the sampled values win there). Overrides of a whole
    list or mapping that holds a sampled field (``pushes: [...]``) are
    not counted: the field is sampled on top of them, as intended."""
    leaves = []

    def Walk(node, prefix):
        for key, value in node.items():
            tokens = prefix + (key,)
            if isinstance(value, dict) and value:
                Walk(value, tokens)
            else:
                leaves.append(tokens)
    Walk(overrides or {}, ())
    return [f.path for f in sweep.fields
            if any(len(leaf) >= len(f.tokens) and
                   leaf[:len(f.tokens)] == f.tokens for leaf in leaves)]


def DefaultValidateDir(split: str = DEFAULT_SPLIT,
                       overrides: typing.Optional[dict] = None,
                       root=None) -> Path:
    """``out/validate`` for the validation split, ``out/validate-tuning``
    for the tuning split, each with ``-<8 hex digits of the overrides'
    hash>`` when there are overrides (``runner.OverridesDigest``), so a
    tuned parameter file's runs keep apart. ``root`` replaces ``out``."""
    from cpg_drake.studies.sweep.runner import OverridesDigest
    name = "validate" + ("" if split == DEFAULT_SPLIT else f"-{split}")
    if overrides:
        name += f"-{OverridesDigest(overrides)}"
    return Path("out" if root is None else root) / name


def ReadOverrides(text: typing.Optional[str], what: str = "--overrides"
                  ) -> typing.Optional[dict]:
    """Scenario overrides from YAML text or the path of a YAML file (e.g.
    a tune's ``best.yaml``); None for none.

    Raises:
        ValueError: not YAML, or not a mapping.
    """
    if text is None or not str(text).strip():
        return None
    path = Path(str(text))
    if "\n" not in str(text) and str(text).endswith((".yaml", ".yml")):
        text = ReadText(path, f"{what} file")
    try:
        data = yaml.load(text, Loader=_Loader)
    except yaml.YAMLError as e:
        raise ValueError(f"{what} is not valid YAML: "
                         f"{str(e).splitlines()[0]}") from None
    if data is None:
        return None
    if not isinstance(data, dict):
        raise ValueError(f"{what} must be a YAML mapping of scenario fields, "
                         f"got {data!r}")
    return data or None


# ----------------------------------------------------------------------------
# Running.

def RunValidate(selection, out_dir=None, split: str = DEFAULT_SPLIT,
                workers: typing.Optional[int] = None, scheduler=None,
                overrides: typing.Optional[dict] = None,
                limit: typing.Optional[int] = None, progress: bool = True,
                run_fn=None, retry_failed: bool = False,
                compare_dir=None, weights: typing.Optional[dict] = None,
                title: typing.Optional[str] = None) -> dict:
    """Runs the sets of ``selection`` in one split, each through
    ``RunSweep`` into ``out_dir/runs/<suite>/<set>``, and writes the report
    (also when interrupted, with the runs that finished).

    Args:
        selection: ``ParseSelection``'s list, or suite names / items.
        out_dir: The output directory (default ``DefaultValidateDir``).
        split: ``validation`` (default) or ``tuning``.
        workers, scheduler, progress, run_fn, retry_failed: As
            ``RunSweep``'s.
        overrides: YAML merged into every run (e.g. tuned parameters).
        limit: At most this many runs per set (the first ones).
        compare_dir: A baseline validate output to compare with.
        weights: The run score's weights (``RunScore``).
        title: The report's title.

    Returns:
        The report (as ``report.json``).
    """
    from cpg_drake.studies.sweep.runner import RunSweep
    if split not in SPLITS:
        raise ValueError(f"split must be one of {list(SPLITS)}, got "
                         f"{split!r}")
    if selection and isinstance(selection[0], str):
        selection = ParseSelection(selection)
    selection = list(selection or ParseSelection())
    out = Path(out_dir) if out_dir is not None else DefaultValidateDir(
        split, overrides)
    baseline = LoadReport(compare_dir) if compare_dir is not None else None
    planned = []
    for suite, set_names in selection:
        for set_name in set_names:
            sweep = suite.SetSweep(set_name, split, limit, overrides)
            for path in OverlappingOverrides(overrides, sweep):
                print(f"warning: {suite.name}:{set_name} samples {path!r}, "
                      f"which the overrides also set; the sampled values "
                      f"win", file=sys.stderr)
            sweep.Runs()  # fails fast, before anything is simulated
            planned.append((suite, set_name, sweep))
    done = {}
    finished = False
    try:
        for suite, set_name, sweep in planned:
            done[(suite.name, set_name)] = RunSweep(
                sweep, out / "runs" / suite.name / set_name,
                workers=workers, scheduler=scheduler, progress=progress,
                retry_failed=retry_failed, run_fn=run_fn, summarize=False)
        finished = True
    finally:
        try:
            entries = []
            for suite, set_name, sweep in planned:
                records = done.get((suite.name, set_name))
                if records is None:  # interrupted: what was recorded
                    records = _Recorded(sweep, out / "runs" / suite.name /
                                        set_name)
                entries.append((suite, set_name, sweep, records))
            report = BuildReport(entries, split, overrides, limit, weights)
            if baseline is not None:
                report["compare"] = CompareReports(report, baseline,
                                                   str(compare_dir))
            WriteReport(report, out, title)
        except Exception as e:
            if finished:
                raise
            # Never hide the error (or ^C) that stopped the runs.
            warnings.warn(f"could not write the validate report: "
                          f"{type(e).__name__}: {e}")
    return report


def _Recorded(sweep: Sweep, directory: Path) -> typing.List[dict]:
    """The records of a sweep's runs already in its results file."""
    from cpg_drake.studies.sweep.results import (RESULTS_FILE, LatestResults,
                                                 ReadResults)
    latest = LatestResults(ReadResults(directory / RESULTS_FILE))
    return [dict(latest[run.run_id], index=run.index) for run in sweep.Runs()
            if run.run_id in latest]


# ----------------------------------------------------------------------------
# The report.

def BuildReport(entries, split: str, overrides: typing.Optional[dict],
                limit: typing.Optional[int],
                weights: typing.Optional[dict] = None) -> dict:
    """The report's data from ``(suite, set name, sweep, records)``
    entries (``RunValidate`` writes it with ``WriteReport``)."""
    weights = CheckScoreWeights(weights)
    report = {"written": IsoTime(), "split": split,
              "overrides": JsonSafe(overrides or {}), "limit": limit,
              "score_weights": weights, "suites": {}}
    total = Tally()
    for suite, set_name, sweep, records in entries:
        s = suite.Set(set_name)
        suite_data = report["suites"].setdefault(suite.name, {
            "description": suite.description, "source": suite.source,
            "split_seed": suite.splits[split].seed,
            "split_fields": {p: f.Describe() for p, f in _ParseFields(
                suite.splits[split].fields, "split").items()},
            "sets": {}, "total": None, "_tally": Tally()})
        tally = Tally()
        factors = [f for f in sweep.fields if f.path in s.fields]
        bounds = {f.path: (f.low, f.high) for f in factors
                  if f.kind in ("uniform", "integers")}
        per_factor = {}
        for f in factors:
            labels, key = Categories(
                (r["point"].get(f.path) for r in records), bounds.get(f.path),
                s.bins.get(f.path) if f.kind != "choice" else None)
            groups = {label: Tally() for label in labels}
            per_factor[f.path] = (groups, key)
        reasons, failures, outcomes = {}, [], []
        for r in sorted(records, key=lambda r: r.get("index", 0)):
            score = RunScore(r, weights)
            tally.Add(r, score)
            for path, (groups, key) in per_factor.items():
                groups[key(r["point"].get(path))].Add(r, score)
            reason = r.get("failure_reason") if r.get("status") == \
                STATUS_OK else f"{r.get('status')}: {r.get('error')}"
            if not r.get("success"):
                pattern = ReasonPattern(str(reason))
                entry = reasons.setdefault(pattern, {"runs": 0,
                                                     "example": str(reason)})
                entry["runs"] += 1
                failures.append({"run_id": r["run_id"],
                                 "sample": r.get("sample", r.get("index")),
                                 "point": r.get("point"),
                                 "status": r.get("status"),
                                 "reason": reason,
                                 "scenario_yaml": r.get("scenario_yaml")})
            outcomes.append({"run_id": r["run_id"],
                             "sample": r.get("sample", r.get("index")),
                             "point": r.get("point"),
                             "status": r.get("status"),
                             "success": bool(r.get("success")),
                             "reason": None if r.get("success") else reason,
                             "score": score})
            total.Add(r, score)
            suite_data["_tally"].Add(r, score)
        pairs = []
        for pair in ([tuple(s.axes)] if s.axes else []) + list(s.heatmaps):
            pair = (pair[0], pair[1] if len(pair) > 1 else None)
            if pair not in pairs:
                pairs.append(pair)
        suite_data["sets"][set_name] = {
            "description": s.description,
            "base_scenario": s.base_scenario,
            "fields": [f"{f.path}: {f.Describe()}" for f in factors],
            "sampling_seed": sweep.seed,
            "planned": sweep.samples,
            "samples_in_split": s.samples[split],
            **tally.ToData(),
            "factors": {path: {label: t.ToData() for label, t in
                               groups.items()}
                        for path, (groups, _) in per_factor.items()},
            "failure_reasons": dict(sorted(reasons.items(),
                                           key=lambda kv: -kv[1]["runs"])),
            "failures": failures,
            "outcomes": outcomes,
            "heatmap_pairs": [list(p) for p in pairs],
            "bins": dict(s.bins), "bounds": {k: list(v) for k, v in
                                            bounds.items()},
        }
    for suite_data in report["suites"].values():
        suite_data["total"] = suite_data.pop("_tally").ToData()
    report["total"] = total.ToData()
    return report


def LoadReport(directory) -> dict:
    """A validate output's ``report.json``.

    Raises:
        ValueError: missing or not valid.
    """
    path = Path(directory) / REPORT_JSON
    report = ReadJson(path, "validate report")
    if not isinstance(report, dict) or "suites" not in report:
        raise ValueError(f"{path} is not a cpg-drake validate report")
    return report


def CompareReports(report: dict, baseline: dict,
                   baseline_name: str = "baseline") -> dict:
    """The runs whose outcome flipped between ``baseline`` and ``report``.

    Runs are matched by suite, set and sample number, and count only if
    their sampled point is the same (the same sampled scenario; run ids
    differ when the overrides do) and both completed. Returns per set the
    counts (``matched``, ``both_succeeded``, ``both_failed``,
    ``success_to_failure``, ``failure_to_success``, ``unmatched``) and the
    flipped runs.

    Raises:
        ValueError: the two are of different splits.
    """
    if baseline.get("split") != report.get("split"):
        raise ValueError(f"cannot compare the {report.get('split')} split "
                         f"with a baseline of the {baseline.get('split')} "
                         f"split ({baseline_name})")
    result = {"baseline": baseline_name,
              "baseline_overrides": baseline.get("overrides"),
              "sets": {}, "total": {}}
    keys = ("matched", "both_succeeded", "both_failed", "success_to_failure",
            "failure_to_success", "unmatched")
    total = dict.fromkeys(keys, 0)
    for suite_name, suite_data in report["suites"].items():
        for set_name, set_data in suite_data["sets"].items():
            old_set = baseline.get("suites", {}).get(suite_name, {}).get(
                "sets", {}).get(set_name)
            counts = dict.fromkeys(keys, 0)
            flipped = []
            old_runs = {r["sample"]: r for r in (old_set or {}).get(
                "outcomes", [])}
            for run in set_data["outcomes"]:
                old = old_runs.get(run["sample"])
                if old is None or old.get("point") != run.get("point") or \
                        old.get("status") != STATUS_OK or \
                        run.get("status") != STATUS_OK:
                    counts["unmatched"] += 1
                    continue
                counts["matched"] += 1
                if old["success"] and run["success"]:
                    counts["both_succeeded"] += 1
                elif not old["success"] and not run["success"]:
                    counts["both_failed"] += 1
                else:
                    kind = ("success_to_failure" if old["success"] else
                            "failure_to_success")
                    counts[kind] += 1
                    flipped.append({"sample": run["sample"], "flip": kind,
                                    "point": run.get("point"),
                                    "run_id": run["run_id"],
                                    "baseline_run_id": old["run_id"],
                                    "reason": run.get("reason"),
                                    "baseline_reason": old.get("reason")})
            for key in keys:
                total[key] += counts[key]
            result["sets"][f"{suite_name}:{set_name}"] = {
                **counts, "in_baseline": old_set is not None,
                "flipped": flipped}
    result["total"] = total
    return result


def _Pct(interval) -> str:
    if not interval:
        return "n/a"
    return f"{100 * interval[0]:.1f}–{100 * interval[1]:.1f}%"


def _Cell(text) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _SummaryRow(label_a, label_b, data) -> str:
    rate = (f"{100 * data['success_rate']:.1f}%" if data["completed"]
            else "n/a")
    score = f"{data['score']:.3f}" if data.get("score") is not None else \
        "n/a"
    return (f"| {label_a} | {label_b} | {data['runs']} | "
            f"{data['successes']}/{data['completed']} | {rate} | "
            f"{_Pct(data['wilson95'])} | {data['errors']} | {score} |")


def _FailureFile(out: Path, suite: str, set_name: str, failure: dict
                 ) -> Path:
    return (out / "failures" / suite / set_name /
            f"{int(failure['sample']):04d}-{failure['run_id']}.yaml")


def ReproduceCommand(path) -> str:
    """The command line that reruns a failure's scenario file
    (``.../failures/<suite>/<set>/<sample>-<run id>.yaml``), into
    ``out/repro/<suite>-<set>-<sample>-<run id>``."""
    path = Path(path)
    name = "-".join([path.parent.parent.name, path.parent.name, path.stem])
    return (f"cpg-drake run --scenario-text \"$(cat {path})\" --out "
            f"out/repro/{name}")


def WriteReport(report: dict, out_dir, title: typing.Optional[str] = None
                ) -> dict:
    """Writes ``report.md``, ``report.json``, ``figures/`` and
    ``failures/`` (see the module docstring); returns the file paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    figures = out / "figures"
    files = {"report_md": str(out / REPORT_MD),
             "report_json": str(out / REPORT_JSON), "figures": []}
    # Failure files: rewritten for the sets reported (stale ones go).
    for suite_name, suite_data in report["suites"].items():
        for set_name, set_data in suite_data["sets"].items():
            shutil.rmtree(out / "failures" / suite_name / set_name,
                          ignore_errors=True)
            for failure in set_data["failures"]:
                path = _FailureFile(out, suite_name, set_name, failure)
                kind = ("failed" if failure["status"] == STATUS_OK else
                        f"error ({failure['status']})")
                header = (f"# {suite_name}:{set_name} ({report['split']} "
                          f"split), sample {failure['sample']}, run "
                          f"{failure['run_id']}\n# point: "
                          f"{FormatPoint(failure.get('point') or {})}\n"
                          f"# {kind}: {failure['reason']}\n"
                          f"# rerun: {ReproduceCommand(path)}\n")
                WriteTextAtomic(path, header + (failure.get("scenario_yaml")
                                                or ""))
                failure["scenario_file"] = str(path)
                failure["command"] = ReproduceCommand(path)
    # Figures.
    if report["suites"]:
        path = figures / "success_rates.png"
        PlotSuccessRates(report, path)
        files["figures"].append(str(path))
    for suite_name, suite_data in report["suites"].items():
        for set_name, set_data in suite_data["sets"].items():
            set_data["heatmaps"] = []
            records = [{"run_id": r["run_id"], "point": r["point"],
                        "status": r["status"], "success": r["success"]}
                       for r in set_data["outcomes"]]
            if not records:
                continue
            others = [p for p in set_data["factors"]]
            for x, y in set_data["heatmap_pairs"]:
                name = (f"{suite_name}__{set_name}__{SafeName(x)}"
                        + (f"_vs_{SafeName(y)}" if y else "") + ".png")
                rest = [p for p in others if p not in (x, y)]
                title_text = (f"{suite_name}:{set_name} ({report['split']})"
                              + (f", over all {', '.join(rest)}" if rest
                                 else ""))
                PlotSuccessHeatMap(
                    records, x, y, figures / name, title_text,
                    {k: tuple(v) for k, v in set_data["bounds"].items()},
                    {k: v for k, v in set_data["bins"].items()
                     if k in set_data["bounds"]})
                set_data["heatmaps"].append({"x": x, "y": y, "path": str(
                    figures / name)})
                files["figures"].append(str(figures / name))
    WriteTextAtomic(out / REPORT_MD, FormatReport(report, out, title))
    data = copy.deepcopy(report)
    for suite_data in data["suites"].values():
        for set_data in suite_data["sets"].values():
            for failure in set_data["failures"]:
                failure.pop("scenario_yaml", None)
    WriteJsonAtomic(out / REPORT_JSON, JsonSafe(data))
    return files


def FormatReport(report: dict, out: Path,
                 title: typing.Optional[str] = None) -> str:
    """``report.md``'s text."""
    lines = [f"# {title or 'Robustness report'}: {report['split']} split",
             "",
             f"* written: {report['written']}",
             f"* overrides on every run: "
             f"`{json.dumps(report['overrides'])}`",
             "* runs per set: " + (f"at most {report['limit']} (--limit)"
                                    if report.get("limit") else
                                    "all of the split"),
             "* success rate: successes over the completed runs (status "
             "ok); errors (failed or crashed runs) are counted apart",
             "* 95% interval: the Wilson score interval of that rate",
             f"* score: the mean run score in [0, 1] (RunScore, weights "
             f"{json.dumps(report['score_weights'])}: success, progress "
             f"ratio clipped to [0, 1], 1 - max tilt / fall limit)",
             "", "## Summary", "",
             "| suite | set | runs | successes/completed | success rate | "
             "95% interval | errors | score |",
             "|---|---|---|---|---|---|---|---|"]
    for suite_name, suite_data in report["suites"].items():
        for set_name, set_data in suite_data["sets"].items():
            lines.append(_SummaryRow(suite_name, set_name, set_data))
        if len(suite_data["sets"]) > 1:
            lines.append(_SummaryRow(f"**{suite_name}**", "(all sets, "
                                     "pooled)", suite_data["total"]))
    if len(report["suites"]) > 1:
        lines.append(_SummaryRow("**all**", "(pooled)", report["total"]))
    lines += ["", "![success rates with 95% intervals]"
                  "(figures/success_rates.png)", ""]
    compare = report.get("compare")
    if compare:
        lines += _FormatCompare(compare)
    for suite_name, suite_data in report["suites"].items():
        lines += [f"## Suite `{suite_name}`", ""]
        if suite_data.get("description"):
            lines += [suite_data["description"], ""]
        lines += [f"* source: `{suite_data['source']}`"
                  if suite_data.get("source") else "* source: (in memory)",
                  f"* split seed: {suite_data['split_seed']}"]
        for path, text in suite_data["split_fields"].items():
            lines.append(f"* layout field `{path}`: {text} (this split)")
        lines.append("")
        for set_name, s in suite_data["sets"].items():
            lines += [f"### `{suite_name}:{set_name}`", ""]
            if s.get("description"):
                lines += [s["description"], ""]
            lines += [f"* base scenario: `{s['base_scenario']}`"
                      if s["base_scenario"] else
                      "* base scenario: the Scenario defaults",
                      f"* runs: {s['runs']} recorded of {s['planned']} "
                      f"planned ({s['samples_in_split']} in the split); "
                      f"sampling seed {s['sampling_seed']}",
                      f"* **success rate: {FormatRate(s)}**, errors "
                      f"{s['errors']}, score "
                      + (f"{s['score']:.3f}" if s["score"] is not None
                         else "n/a")]
            lines += [f"* factor `{text}`" for text in s["fields"]]
            lines.append("")
            for heat in s.get("heatmaps", []):
                rel = Path(heat["path"]).relative_to(out)
                label = heat["x"] + (f" x {heat['y']}" if heat["y"] else "")
                lines += [f"![{label}]({rel})", ""]
            for path, groups in s["factors"].items():
                lines += [f"#### `{path}`", "",
                          "| value | runs | successes/completed | success "
                          "rate | 95% interval | errors |",
                          "|---|---|---|---|---|---|"]
                for label, g in groups.items():
                    rate = (f"{100 * g['success_rate']:.0f}%"
                            if g["completed"] else "n/a")
                    lines.append(f"| {_Cell(label)} | {g['runs']} | "
                                 f"{g['successes']}/{g['completed']} | "
                                 f"{rate} | {_Pct(g['wilson95'])} | "
                                 f"{g['errors']} |")
                lines.append("")
            if s["failure_reasons"]:
                lines += ["#### Why runs failed", "",
                          "| reason (numbers as #) | runs | example |",
                          "|---|---|---|"]
                for pattern, entry in s["failure_reasons"].items():
                    lines.append(f"| {_Cell(pattern)} | {entry['runs']} | "
                                 f"{_Cell(entry['example'])} |")
                lines += ["", "#### Failed runs and how to rerun them", ""]
                for failure in s["failures"][:_MAX_LISTED_FAILURES]:
                    lines.append(
                        f"* sample {failure['sample']} "
                        f"{FormatPoint(failure.get('point') or {})}: "
                        f"{_Cell(failure['reason'])}  \n  "
                        f"`{failure.get('command', '')}`")
                if len(s["failures"]) > _MAX_LISTED_FAILURES:
                    more = len(s["failures"]) - _MAX_LISTED_FAILURES
                    lines.append(f"* ... and {more} more (every one in "
                                 f"report.json and failures/)")
                lines.append("")
    return "\n".join(lines)


def _FormatCompare(compare: dict) -> typing.List[str]:
    lines = [f"## Compared with `{compare['baseline']}`", "",
             f"Baseline overrides: "
             f"`{json.dumps(compare.get('baseline_overrides'))}`. Runs are "
             f"matched by suite, set and sample number (the same sampled "
             f"scenario, whatever the overrides); unmatched: not in the "
             f"baseline, another point, or an error in either.", "",
             "| set | matched | both succeeded | both failed | success → "
             "failure | failure → success | unmatched |",
             "|---|---|---|---|---|---|---|"]
    for name, c in list(compare["sets"].items()) + [("**all**",
                                                    compare["total"])]:
        lines.append(f"| {name} | {c['matched']} | {c['both_succeeded']} | "
                     f"{c['both_failed']} | {c['success_to_failure']} | "
                     f"{c['failure_to_success']} | {c['unmatched']} |")
    gained = compare["total"]["failure_to_success"]
    lost = compare["total"]["success_to_failure"]
    lines += ["", f"Sign test over all the matched runs (two-sided, exact): "
              f"p = {SignTest(gained, lost):.3g} for {gained} gained "
              f"against {lost} lost."]
    lines.append("")
    flipped = [(name, f) for name, c in compare["sets"].items()
               for f in c["flipped"]]
    if flipped:
        lines += ["Flipped runs:", ""]
        for name, f in flipped:
            arrow = ("success → failure" if f["flip"] == "success_to_failure"
                     else "failure → success")
            why = f["reason"] if f["flip"] == "success_to_failure" else \
                f["baseline_reason"]
            lines.append(f"* {name} sample {f['sample']} "
                         f"{FormatPoint(f.get('point') or {})}: {arrow} "
                         f"({_Cell(why)})")
        lines.append("")
    return lines


def PlotSuccessRates(report: dict, path) -> Path:
    """Every set's success rate with its 95% Wilson interval (a horizontal
    error-bar chart), drawn with matplotlib's Agg canvas."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    rows = [(f"{suite}:{name}", s) for suite, data in
            report["suites"].items() for name, s in data["sets"].items()]
    fig = Figure(figsize=(7.5, max(2.2, 0.45 * len(rows) + 1.2)))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    for i, (label, s) in enumerate(reversed(rows)):
        if not s["completed"]:
            ax.text(0.5, i, "no completed run", ha="center", va="center",
                    fontsize=8, color="0.4")
            continue
        lo, hi = s["wilson95"]
        rate = s["success_rate"]
        ax.errorbar([rate], [i], xerr=[[rate - lo], [hi - rate]], fmt="o",
                    color="tab:blue", ecolor="tab:blue", capsize=3)
        ax.text(1.02, i, f"{s['successes']}/{s['completed']}", va="center",
                fontsize=8, transform=ax.get_yaxis_transform())
    ax.set_ylim(-0.6, len(rows) - 0.4)
    ax.set_yticks(range(len(rows)))
    ax.set_yticklabels([label for label, _ in reversed(rows)], fontsize=8)
    ax.set_xlim(-0.02, 1.02)
    ax.set_xlabel("success rate (95% Wilson interval)")
    ax.set_title(f"{report['split']} split", fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp, dpi=110)
    tmp.replace(path)
    return path


def FormatSummaryLines(report: dict) -> typing.List[str]:
    """One line per set (and suite), as ``cpg-drake validate`` prints."""
    lines = []
    for suite_name, suite_data in report["suites"].items():
        for set_name, s in suite_data["sets"].items():
            lines.append(f"  {suite_name}:{set_name}: {FormatRate(s)}, "
                         f"{s['errors']} errors, score "
                         + (f"{s['score']:.3f}" if s["score"] is not None
                            else "n/a")
                         + (f" ({s['runs']} of {s['planned']} runs)"
                            if s["runs"] < s["planned"] else ""))
    return lines

