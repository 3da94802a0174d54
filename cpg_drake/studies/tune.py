"""Tuning the controller's gains with Optuna on a suite's tuning split, and
scoring the result on its validation split against the untuned defaults
(``cpg-drake tune``).

    cpg-drake tune reflex_gains --trials 40 --workers 2
    cpg-drake tune models/tune/reflex_gains.yaml --trials 3 --limit 2 \\
        --overrides '{duration_s: 0.5}'          # a smoke check

Tune file format
----------------
A YAML mapping (``models/tune/*.yaml``)::

    name: reflex_gains               # optional; default: the file's stem
    description: "..."               # optional
    params:                          # scenario field path -> search space
      reflexes.rpy.k_rpy: {float: [0.5, 5.0], log: true}
      reflexes.collision.hold_s: {float: [0.04, 0.2], step: 0.01}
      some.integer_field: {int: [1, 8]}          # also with log or step
      reflexes.collision.direction: {categorical: [lift, force]}
    objective:
      sets: [rock_bars:bars_2_6, {set: push:sides, weight: 1.0}]
                                     # suite sets scored on their tuning
                                     #   split (SUITE:SET or SUITE for all
                                     #   of its sets; weight default 1)
      weights: {success: 1.0, progress: 0.5, tilt: 0.5}
                                     # optional; the run score's weights
    validate: [rock_bars, push]      # optional; scored on the validation
                                     #   split at the end (default: the
                                     #   objective's sets)
    overrides: {}                    # optional; YAML merged into every run
    sampler: tpe                     # optional; tpe (default) or cmaes
    seed: 0                          # optional; the sampler's seed
    trials: 40                       # optional; the default budget
    startup_trials: 10               # optional; random trials first
    enqueue_defaults: true           # optional; trial 0 is the current
                                     #   defaults (Scenario's values)

Parameter paths are scenario fields (``cpg-drake scenarios --fields``)
without list indices; they must not be fields the objective's sets
sample. A trial sets them on every run of every set (after the suite's
and the set's overrides).

The objective
-------------
A trial runs the tuning split of each objective set (``--limit K``: the
first K runs) and scores each run with ``validate.RunScore``: the weighted
mean (default weights 1, 0.5, 0.5) of success (0 or 1), the progress ratio
clipped to [0, 1] and the tilt margin 1 - max(|roll|, |pitch|) /
``fall.max_tilt_deg`` clipped to [0, 1]; a run that errored scores 0. The
trial's value, maximised, is the weighted mean over the sets of each set's
mean run score. The margins make it continuous: a change that keeps every
run successful but walks closer to the commanded distance, or tilts less,
still scores higher, where the bare success count would be flat.

The study and its budget
------------------------
The study (named after the tune) lives in an Optuna RDB storage: the
SQLite file ``DIR/study.db`` by default, or any ``--storage`` URL. Each
trial's runs go through the sweep runner into ``DIR/trials/<number>/
<suite>/<set>/`` (``results.jsonl``: crash isolation and resume).
``--trials N`` is the study's total of completed trials: a run with
``--trials 2`` then one with ``--trials 3`` leaves one study of 3 trials.

* A run stopped by ^C marks its trial failed and interrupted; the next run
  enqueues its parameters again as a new trial (``retry_of``), which starts
  from the interrupted trial's recorded runs.
* A process killed outright leaves its trial running; the storage's
  heartbeat (every 30 s) fails it once it is 120 s stale, and Optuna's
  ``RetryFailedTrialCallback`` enqueues it again.
* Several processes may share one study (trial-level parallelism): start
  ``cpg-drake tune TUNE.yaml --out DIR`` (or the same ``--storage URL``)
  in several shells or machines, e.g. ``--workers 1`` each; each takes the
  next trial until the study has N. The samplers are built for that (TPE's
  ``constant_liar``). SQLite suits processes on one machine; across
  machines use a database server URL (``postgresql://...``).
  ``--no-validate`` on all but one keeps the final validation to one
  process. Or keep one tune process and give each trial's runs to Dask
  (``--scheduler``).
* The same sampler seed proposes the same trials: trial number n is
  sampled by a sampler seeded with ``TrialSeed(seed, n)``, so a study
  resumed in several runs proposes what one uninterrupted run does.

When the study has its N trials (or had them already), the best trial's
parameters are written as a scenario override file, ``DIR/best.yaml``
(``cpg-drake run --scenario-text "$(cat DIR/best.yaml)"``, ``cpg-drake
validate --overrides DIR/best.yaml``), Optuna's plots as PNG
(``optimization_history.png``, ``param_importances.png``), and the best
parameters and the untuned defaults are run on the validation split
through ``validate.RunValidate`` (``DIR/validation/defaults/``,
``DIR/validation/best-<hash>/``, compared run by run); ``DIR/
tune_report.md`` (and ``.json``) has the two scores, counts and Wilson
intervals.
"""

import copy
import dataclasses
import hashlib
import inspect
import json
import math
import shutil
import sys
import time
import typing
import warnings
from pathlib import Path

import yaml

from cpg_drake.io import ReadText, WriteJsonAtomic, WriteTextAtomic
from cpg_drake.simulation.fields import MergeInto, ParseFieldPath
from cpg_drake.studies.sweep.spec import (FormatValue, JsonSafe, ReadMapping,
                                          SafeName)
from cpg_drake.studies.validate import (CheckScoreWeights, FormatRate,
                                        ParseSelection, RunScore,
                                        RunValidate, Suite, Tally)

SAMPLERS = ("tpe", "cmaes")
DEFAULT_TRIALS = 40
DEFAULT_STARTUP_TRIALS = 10
BEST_FILE = "best.yaml"
REPORT_MD = "tune_report.md"
REPORT_JSON = "tune_report.json"
STUDY_FILE = "study.db"
# The RDB storage's heartbeat: a running trial whose process has not
# written for GRACE_S (killed outright) is failed and enqueued again.
HEARTBEAT_S = 30
GRACE_S = 120
_WAIT_POLL_S = 10.0

_TUNE_KEYS = ("name", "description", "params", "objective", "validate",
              "overrides", "sampler", "seed", "trials", "startup_trials",
              "enqueue_defaults")
_PARAM_KINDS = ("float", "int", "categorical")
_Loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
_Dumper = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


# ----------------------------------------------------------------------------
# Tune files.

@dataclasses.dataclass
class TuneParam:
    """One searched scenario field.

    Attributes:
        path: The field path (``reflexes.rpy.k_rpy``).
        kind: ``float``, ``int`` or ``categorical``.
        low, high: The range (float and int).
        log: Search on a log scale.
        step: The grid step, or None.
        choices: The values (categorical).
    """

    path: str
    kind: str
    low: typing.Optional[float] = None
    high: typing.Optional[float] = None
    log: bool = False
    step: typing.Optional[float] = None
    choices: typing.Optional[list] = None

    def Suggest(self, trial):
        """The trial's value (``trial.suggest_*``)."""
        if self.kind == "float":
            return trial.suggest_float(self.path, self.low, self.high,
                                       log=self.log, step=self.step)
        if self.kind == "int":
            return trial.suggest_int(self.path, self.low, self.high,
                                     log=self.log, step=self.step or 1)
        return trial.suggest_categorical(self.path, self.choices)

    def Contains(self, value) -> bool:
        """Whether ``value`` is in the search space."""
        if self.kind == "categorical":
            return any(value == c and type(value) is type(c)
                       for c in self.choices)
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return False
        return self.low <= value <= self.high and (
            self.kind == "float" or float(value).is_integer())

    def Describe(self) -> str:
        """``float in [0.5, 5] (log)``, ``one of lift, force``, ..."""
        if self.kind == "categorical":
            return "one of " + ", ".join(FormatValue(c) for c in self.choices)
        extra = [x for x in ("log" if self.log else None,
                             f"step {self.step:g}" if self.step else None)
                 if x]
        return (f"{self.kind} in [{self.low:g}, {self.high:g}]"
                + (f" ({', '.join(extra)})" if extra else ""))

    def ToData(self) -> dict:
        """The tune-file spec."""
        if self.kind == "categorical":
            return {"categorical": list(self.choices)}
        data = {self.kind: [self.low, self.high]}
        if self.log:
            data["log"] = True
        if self.step is not None:
            data["step"] = self.step
        return data


@dataclasses.dataclass
class ObjectiveSet:
    """One suite set of the objective, with its weight."""

    suite: Suite
    set_name: str
    weight: float = 1.0

    @property
    def label(self) -> str:
        """``suite:set``."""
        return f"{self.suite.name}:{self.set_name}"


@dataclasses.dataclass
class Tune:
    """A parsed tune file (see the module docstring for the format)."""

    name: str
    params: typing.List[TuneParam]
    objective: typing.List[ObjectiveSet]
    validate: list
    description: str = ""
    score_weights: dict = dataclasses.field(default_factory=dict)
    overrides: dict = dataclasses.field(default_factory=dict)
    sampler: str = "tpe"
    seed: int = 0
    trials: int = DEFAULT_TRIALS
    startup_trials: int = DEFAULT_STARTUP_TRIALS
    enqueue_defaults: bool = True
    source: typing.Optional[str] = None


def _Number(value, what, integer=False):
    if isinstance(value, bool) or not isinstance(
            value, int if integer else (int, float)) or not math.isfinite(
            value):
        kind = "an integer" if integer else "a finite number"
        raise ValueError(f"{what} must be {kind}, got {value!r}")
    return value


def _ParseParam(path, spec) -> TuneParam:
    what = f"params: {path!r}"
    try:
        tokens = ParseFieldPath(path)
    except ValueError as e:
        raise ValueError(f"{what}: {e}") from None
    if any(isinstance(t, int) for t in tokens):
        raise ValueError(f"{what}: a tuned field cannot be inside a list "
                         f"(the best parameters are written as a mapping)")
    if not isinstance(spec, dict):
        raise ValueError(f"{what}: expected {{float: [lo, hi]}}, {{int: "
                         f"[lo, hi]}} or {{categorical: [...]}}, got "
                         f"{spec!r}")
    kinds = [k for k in spec if k in _PARAM_KINDS]
    if len(kinds) != 1:
        raise ValueError(f"{what}: give exactly one of {list(_PARAM_KINDS)}")
    kind = kinds[0]
    extra = [k for k in spec if k != kind]
    allowed = () if kind == "categorical" else ("log", "step")
    unknown = [k for k in extra if k not in allowed]
    if unknown:
        raise ValueError(f"{what}: unknown key(s) {unknown} for {kind} "
                         f"(allowed: {list(allowed)})")
    arg = spec[kind]
    if kind == "categorical":
        if not isinstance(arg, list) or not arg:
            raise ValueError(f"{what}: categorical needs a non-empty list")
        for value in arg:
            if value is not None and not isinstance(value, (bool, int, float,
                                                            str)):
                raise ValueError(f"{what}: categorical values are null, "
                                 f"booleans, numbers or strings, got "
                                 f"{value!r}")
        if len({json.dumps(v) for v in arg}) != len(arg):
            raise ValueError(f"{what}: a categorical value is listed twice")
        return TuneParam(path, kind, choices=list(arg))
    integer = kind == "int"
    if not isinstance(arg, list) or len(arg) != 2:
        raise ValueError(f"{what}: {kind} needs [lo, hi], got {arg!r}")
    lo = _Number(arg[0], f"{what}: lo", integer)
    hi = _Number(arg[1], f"{what}: hi", integer)
    if not lo < hi:
        raise ValueError(f"{what}: needs lo < hi, got [{lo}, {hi}]")
    log = spec.get("log", False)
    if not isinstance(log, bool):
        raise ValueError(f"{what}: log must be true or false")
    if log and lo <= 0:
        raise ValueError(f"{what}: a log scale needs lo > 0, got {lo}")
    step = spec.get("step")
    if step is not None:
        step = _Number(step, f"{what}: step", integer)
        if step <= 0:
            raise ValueError(f"{what}: step must be > 0, got {step}")
        if log:
            raise ValueError(f"{what}: log and step cannot be combined")
    return TuneParam(path, kind, low=lo if integer else float(lo),
                     high=hi if integer else float(hi), log=log, step=step)


def _ParseSetRef(item, what) -> ObjectiveSet:
    weight = 1.0
    if isinstance(item, dict):
        unknown = [k for k in item if k not in ("set", "weight")]
        if unknown or "set" not in item:
            raise ValueError(f"{what}: an entry is SUITE:SET or {{set: "
                             f"SUITE:SET, weight: W}}, got {item!r}")
        weight = _Number(item.get("weight", 1.0), f"{what}: weight")
        if weight <= 0:
            raise ValueError(f"{what}: weight must be > 0, got {weight}")
        item = item["set"]
    if not isinstance(item, str):
        raise ValueError(f"{what}: expected SUITE:SET, got {item!r}")
    return [ObjectiveSet(suite, set_name, float(weight))
            for suite, sets in ParseSelection([item]) for set_name in sets]


def ParseTune(data, source=None, name: str = None) -> Tune:
    """Parses a tune file from a mapping or YAML text (see the module
    docstring). The suites are loaded; the parameters' ranges are checked
    against the scenario by ``CheckParams``.

    Raises:
        ValueError: naming the bad key or parameter.
    """
    data = ReadMapping(data, "tune file", _TUNE_KEYS)
    tune_name = data.get("name", name or "tune")
    if not isinstance(tune_name, str) or SafeName(tune_name) != tune_name:
        raise ValueError(f"name must be letters, digits and _, got "
                         f"{tune_name!r}")
    params_data = data.get("params")
    if not isinstance(params_data, dict) or not params_data:
        raise ValueError("params must map at least one scenario field to "
                         "its search space, e.g. params: {reflexes.rpy."
                         "k_rpy: {float: [0.5, 5.0], log: true}}")
    params = [_ParseParam(str(p), s) for p, s in params_data.items()]
    for i, a in enumerate(params):
        for b in params[:i]:
            ta, tb = ParseFieldPath(a.path), ParseFieldPath(b.path)
            if ta[:min(len(ta), len(tb))] == tb[:min(len(ta), len(tb))]:
                raise ValueError(f"params: {a.path!r} and {b.path!r} "
                                 f"overlap")
    objective = data.get("objective")
    if not isinstance(objective, dict) or not objective.get("sets"):
        raise ValueError("objective must give its sets, e.g. objective: "
                         "{sets: [rock_bars:bars_2_6]}")
    unknown = [k for k in objective if k not in ("sets", "weights")]
    if unknown:
        raise ValueError(f"objective: unknown key(s) {unknown}; the keys "
                         f"are ['sets', 'weights']")
    sets_data = objective["sets"]
    if isinstance(sets_data, (str, dict)):
        sets_data = [sets_data]
    sets = []
    for item in sets_data:
        for entry in _ParseSetRef(item, "objective.sets"):
            if entry.label in [s.label for s in sets]:
                raise ValueError(f"objective.sets: {entry.label} is listed "
                                 f"twice")
            sets.append(entry)
    weights = CheckScoreWeights(objective.get("weights"),
                                "objective.weights")
    for entry in sets:
        sweep = entry.suite.SetSweep(entry.set_name, "tuning", limit=1)
        for param in params:
            for f in sweep.fields:
                n = min(len(f.tokens), len(ParseFieldPath(param.path)))
                if f.tokens[:n] == ParseFieldPath(param.path)[:n]:
                    raise ValueError(f"params: {param.path!r} is sampled "
                                     f"by {entry.label} ({f.path}); its "
                                     f"sampled values would win")
    validate_items = data.get("validate")
    if validate_items is None:
        grouped = {}
        for entry in sets:
            grouped.setdefault(entry.suite.name, (entry.suite, []))[1].append(
                entry.set_name)
        validate_selection = list(grouped.values())
    else:
        if isinstance(validate_items, str):
            validate_items = [validate_items]
        if not isinstance(validate_items, list) or not validate_items:
            raise ValueError(f"validate must list SUITE or SUITE:SET items, "
                             f"got {validate_items!r}")
        validate_selection = ParseSelection([str(v) for v in validate_items])
    overrides = data.get("overrides") or {}
    if not isinstance(overrides, dict):
        raise ValueError(f"overrides must be a mapping of scenario fields, "
                         f"got {overrides!r}")
    sampler = data.get("sampler", "tpe")
    if sampler not in SAMPLERS:
        raise ValueError(f"sampler must be one of {list(SAMPLERS)}, got "
                         f"{sampler!r}")
    seed = _Number(data.get("seed", 0), "seed", integer=True)
    trials = _Number(data.get("trials", DEFAULT_TRIALS), "trials",
                     integer=True)
    startup = _Number(data.get("startup_trials", DEFAULT_STARTUP_TRIALS),
                      "startup_trials", integer=True)
    if trials < 1 or startup < 0:
        raise ValueError("trials must be >= 1 and startup_trials >= 0")
    enqueue = data.get("enqueue_defaults", True)
    if not isinstance(enqueue, bool):
        raise ValueError("enqueue_defaults must be true or false")
    return Tune(name=tune_name, params=params, objective=sets,
                validate=validate_selection,
                description=str(data.get("description") or ""),
                score_weights=weights, overrides=copy.deepcopy(overrides),
                sampler=sampler, seed=seed, trials=trials,
                startup_trials=startup, enqueue_defaults=enqueue,
                source=str(source) if source is not None else None)


def LoadTune(path) -> Tune:
    """Loads a tune file.

    Raises:
        ValueError: missing or not valid, naming the file and the problem.
    """
    path = Path(path)
    text = ReadText(path, "tune file")
    try:
        return ParseTune(text, source=path, name=path.stem)
    except ValueError as e:
        raise ValueError(f"{path}: {e}") from None


def ShippedTuneDir() -> Path:
    """``models/tune`` (or the installed ``cpg_drake.models/tune``)."""
    from cpg_drake.resources import ModelsDir
    return ModelsDir() / "tune"


def FindTune(name_or_path: str) -> Tune:
    """A shipped tune file by name (``reflex_gains``) or a file by path.

    Raises:
        ValueError: neither, naming the shipped tune files.
    """
    shipped = ShippedTuneDir() / f"{name_or_path}.yaml"
    if "/" not in name_or_path and not name_or_path.endswith(
            (".yaml", ".yml")) and shipped.exists():
        return LoadTune(shipped)
    if Path(name_or_path).exists():
        return LoadTune(name_or_path)
    names = sorted(p.stem for p in ShippedTuneDir().glob("*.yaml"))
    raise ValueError(f"no tune file {name_or_path!r}: not a shipped one "
                     f"({', '.join(names)}) nor a file")


def NestedOverrides(values: dict) -> dict:
    """Field path -> value as a nested scenario mapping
    (``{"reflexes.rpy.k_rpy": 2}`` -> ``{reflexes: {rpy: {k_rpy: 2}}}``)."""
    result = {}
    for path, value in values.items():
        node = result
        tokens = ParseFieldPath(path)
        for token in tokens[:-1]:
            node = node.setdefault(token, {})
        node[tokens[-1]] = copy.deepcopy(value)
    return result


def DefaultValues(tune: Tune) -> dict:
    """Each parameter's value in the Scenario defaults (path -> value)."""
    from cpg_drake.simulation.scenarios import DumpScenario, Scenario
    data = yaml.load(DumpScenario(Scenario()), Loader=_Loader)
    values = {}
    for param in tune.params:
        node = data
        for token in ParseFieldPath(param.path):
            node = node.get(token) if isinstance(node, dict) else None
        values[param.path] = node
    return values


def CheckParams(tune: Tune, overrides: typing.Optional[dict] = None) -> None:
    """Checks that every end of every parameter's range (each choice) makes
    a valid scenario, on the objective's first base scenario.

    Raises:
        ValueError: naming the parameter and the scenario's complaint.
    """
    entry = tune.objective[0]
    for param in tune.params:
        values = param.choices if param.kind == "categorical" else [
            param.low, param.high]
        for value in values:
            extra = copy.deepcopy(overrides or {})
            MergeInto(extra, NestedOverrides({param.path: value}))
            try:
                entry.suite.SetSweep(entry.set_name, "tuning", 1,
                                     extra).Runs()
            except ValueError as e:
                raise ValueError(f"params: {param.path!r} = "
                                 f"{FormatValue(value)} does not make a "
                                 f"valid scenario: {e}") from None


# ----------------------------------------------------------------------------
# Optuna: storage, samplers, the study.

def TrialSeed(seed: int, number: int) -> int:
    """The seed of the sampler that proposes trial ``number``: the first
    8 hex digits of the SHA-256 of ``"<seed>:<number>"``."""
    digest = hashlib.sha256(f"{seed}:{number}".encode()).hexdigest()
    return int(digest[:8], 16)


def MakeStorage(url: str):
    """An Optuna RDB storage with a heartbeat (a trial whose process died
    is failed after ``GRACE_S`` and enqueued again); SQLite waits up to
    60 s for a lock held by another process."""
    import optuna
    kwargs = {"heartbeat_interval": HEARTBEAT_S, "grace_period": GRACE_S}
    if url.startswith("sqlite"):
        kwargs["engine_kwargs"] = {"connect_args": {"timeout": 60}}
    signature = inspect.signature(optuna.storages.RDBStorage)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning (heartbeat)
        callback = _RetryCallbackClass()(max_retry=3)
        if "heartbeat_stale_trial_callback" in signature.parameters:
            kwargs["heartbeat_stale_trial_callback"] = callback
        else:  # optuna < 4.9
            kwargs["failed_trial_callback"] = callback
        return optuna.storages.RDBStorage(url, **kwargs)


def _RetryCallbackClass():
    """Optuna's callback that enqueues a stale trial again (renamed in
    optuna 4.9)."""
    import optuna
    return getattr(optuna.storages, "RetryHeartbeatStaleTrialCallback",
                   None) or optuna.storages.RetryFailedTrialCallback


def MakeSampler(kind: str, seed: int, startup_trials: int):
    """A TPE or CMA-ES sampler with this seed."""
    import optuna
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # ExperimentalWarning (multivariate)
        if kind == "tpe":
            return optuna.samplers.TPESampler(
                seed=seed, n_startup_trials=startup_trials,
                multivariate=True, constant_liar=True)
        if kind == "cmaes":
            return optuna.samplers.CmaEsSampler(
                seed=seed, n_startup_trials=max(1, startup_trials),
                independent_sampler=optuna.samplers.RandomSampler(seed=seed),
                warn_independent_sampling=False)
    raise ValueError(f"sampler must be one of {list(SAMPLERS)}, got "
                     f"{kind!r}")


def _PerTrialSeedSampler(kind: str, seed: int, startup_trials: int):
    """A sampler that proposes trial n with a fresh ``MakeSampler(kind,
    TrialSeed(seed, n), startup_trials)``: the proposals depend on the seed
    and the study's history only, not on how many processes or runs made
    that history."""
    import optuna

    class PerTrialSeedSampler(optuna.samplers.BaseSampler):
        """Delegates to a sampler made afresh for each trial."""

        def __init__(self):
            self._inner = MakeSampler(kind, TrialSeed(seed, -1),
                                      startup_trials)

        def before_trial(self, study, trial):
            """Makes the trial's sampler (seeded by its number)."""
            self._inner = MakeSampler(kind, TrialSeed(seed, trial.number),
                                      startup_trials)
            self._inner.before_trial(study, trial)

        def infer_relative_search_space(self, study, trial):
            """As the trial's sampler."""
            return self._inner.infer_relative_search_space(study, trial)

        def sample_relative(self, study, trial, search_space):
            """As the trial's sampler."""
            return self._inner.sample_relative(study, trial, search_space)

        def sample_independent(self, study, trial, param_name,
                               param_distribution):
            """As the trial's sampler."""
            return self._inner.sample_independent(study, trial, param_name,
                                                  param_distribution)

        def after_trial(self, study, trial, state, values):
            """As the trial's sampler."""
            self._inner.after_trial(study, trial, state, values)

        def reseed_rng(self):
            """As the trial's sampler."""
            self._inner.reseed_rng()

    return PerTrialSeedSampler()


def DefaultTuneDir(name: str, overrides: typing.Optional[dict] = None,
                   limit: typing.Optional[int] = None) -> Path:
    """``out/tune/<name>``, with ``-<8 hex digits>`` of a hash of the
    command line's overrides and limit when given (a smoke study keeps
    apart from the real one)."""
    from cpg_drake.studies.sweep.runner import OverridesDigest
    out = Path("out") / "tune" / SafeName(name)
    if overrides or limit:
        key = {"overrides": overrides or {}, "limit": limit}
        out = out.with_name(f"{out.name}-{OverridesDigest(key)}")
    return out


def Fingerprint(tune: Tune, overrides: dict,
                limit: typing.Optional[int]) -> str:
    """A hash of what a trial's value means: the search space, the score
    weights and every tuning run of the objective (their resolved
    scenarios, so the suites, ``overrides`` and ``limit``)."""
    key = {"params": [[p.path, p.ToData()] for p in tune.params],
           "score_weights": tune.score_weights, "sets": []}
    for entry in tune.objective:
        runs = entry.suite.SetSweep(entry.set_name, "tuning", limit,
                                    overrides).Runs()
        key["sets"].append([entry.label, entry.weight,
                            [r.scenario_sha256 for r in runs]])
    text = json.dumps(JsonSafe(key), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def OpenStudy(tune: Tune, url: str, fingerprint: str):
    """Creates or loads the tune's study in the storage at ``url``.

    Raises:
        ValueError: the study there was made for another tune
            configuration (another search space, objective, overrides or
            limit).
    """
    import optuna
    study = optuna.create_study(storage=MakeStorage(url),
                                study_name=tune.name, direction="maximize",
                                load_if_exists=True)
    old = study.user_attrs.get("fingerprint")
    if old is None:
        study.set_user_attr("fingerprint", fingerprint)
        study.set_user_attr("params", {p.path: p.ToData()
                                       for p in tune.params})
        study.set_user_attr("objective", [[e.label, e.weight]
                                          for e in tune.objective])
    elif old != fingerprint:
        raise ValueError(f"the study {tune.name!r} in {url} was made for "
                         f"another tune configuration (search space, "
                         f"objective sets, score weights, overrides or "
                         f"--limit differ); use another --out or --storage")
    return study


def _States(study) -> dict:
    from optuna.trial import TrialState
    counts = {state: 0 for state in TrialState}
    for trial in study.get_trials(deepcopy=False):
        counts[trial.state] += 1
    return counts


def _RequeueInterrupted(study) -> typing.List[int]:
    """Enqueues again the parameters of trials stopped by ^C that were not
    enqueued again yet; returns their numbers."""
    from optuna.trial import TrialState
    trials = study.get_trials(deepcopy=False)
    retried = {t.user_attrs.get("retry_of") for t in trials}
    requeued = []
    for t in trials:
        if t.state == TrialState.FAIL and t.user_attrs.get("interrupted") \
                and t.number not in retried:
            study.enqueue_trial(dict(t.params), user_attrs={
                "retry_of": t.number, "defaults": bool(t.user_attrs.get(
                    "defaults"))})
            requeued.append(t.number)
    return requeued


class _Objective:
    """A trial: the objective sets' tuning runs with the trial's
    parameters, through the sweep runner."""

    def __init__(self, tune, out, overrides, limit, workers, scheduler,
                 run_fn, bar):
        self.tune, self.out, self.overrides = tune, out, overrides
        self.limit, self.workers, self.scheduler = limit, workers, scheduler
        self.run_fn, self.bar = run_fn, bar

    def __call__(self, trial) -> float:
        from cpg_drake.studies.sweep.runner import RunSweep
        from cpg_drake.studies.sweep.results import RESULTS_FILE
        params = {p.path: p.Suggest(trial) for p in self.tune.params}
        overrides = copy.deepcopy(self.overrides)
        MergeInto(overrides, NestedOverrides(params))
        frozen = trial.study.get_trials(deepcopy=False)[trial.number]
        retry_of = frozen.user_attrs.get("retry_of")
        if retry_of is None:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # ExperimentalWarning
                retry_of = _RetryCallbackClass().retried_trial_number(frozen)
        trial_dir = self.out / "trials" / str(trial.number)
        per_set, total, weight_sum = {}, 0.0, 0.0
        try:
            for entry in self.tune.objective:
                set_dir = trial_dir / entry.suite.name / entry.set_name
                if retry_of is not None:  # start from the runs it recorded
                    old = (self.out / "trials" / str(retry_of) /
                           entry.suite.name / entry.set_name / RESULTS_FILE)
                    if old.exists() and not (set_dir / RESULTS_FILE).exists():
                        set_dir.mkdir(parents=True, exist_ok=True)
                        shutil.copyfile(old, set_dir / RESULTS_FILE)
                if self.bar is not None:
                    self.bar.set_postfix_str(f"trial {trial.number}: "
                                             f"{entry.label}")
                sweep = entry.suite.SetSweep(entry.set_name, "tuning",
                                             self.limit, overrides)
                records = RunSweep(sweep, set_dir, workers=self.workers,
                                   scheduler=self.scheduler, progress=False,
                                   run_fn=self.run_fn, summarize=False)
                tally = Tally()
                for r in records:
                    tally.Add(r, RunScore(r, self.tune.score_weights))
                data = tally.ToData()
                per_set[entry.label] = data
                total += entry.weight * (data["score"] or 0.0)
                weight_sum += entry.weight
        except KeyboardInterrupt:
            trial.set_user_attr("interrupted", True)
            raise
        value = total / weight_sum
        trial.set_user_attr("sets", per_set)
        trial.set_user_attr("dir", str(trial_dir))
        WriteJsonAtomic(trial_dir / "trial.json", {
            "number": trial.number, "value": value, "params": params,
            "retry_of": retry_of, "sets": per_set})
        return value


def RunTune(tune: Tune, out_dir=None, trials: typing.Optional[int] = None,
            workers: typing.Optional[int] = None, scheduler=None,
            storage: typing.Optional[str] = None,
            sampler: typing.Optional[str] = None,
            seed: typing.Optional[int] = None,
            limit: typing.Optional[int] = None,
            overrides: typing.Optional[dict] = None, progress: bool = True,
            run_fn=None, validate: bool = True) -> dict:
    """Runs trials until the study has ``trials`` completed ones, then
    writes ``best.yaml``, the plots and (``validate``) the validation of the
    best parameters against the defaults (see the module docstring).

    Args:
        tune: From ``LoadTune`` / ``FindTune`` / ``ParseTune``.
        out_dir: The output directory (default ``DefaultTuneDir``).
        trials: The study's total of completed trials (default the tune
            file's ``trials``).
        workers, scheduler, run_fn: As ``RunSweep``'s, for each trial's
            runs (and the validation's).
        storage: An Optuna storage URL (default ``sqlite:///DIR/study.db``).
        sampler, seed: Override the tune file's.
        limit: At most this many runs per set (tuning and validation).
        overrides: YAML merged into every run (after the tune file's).
        progress: A tqdm bar of the trials on stderr.
        validate: Run the validation split at the end.

    Returns:
        The tune report's data (``tune_report.json``).

    Raises:
        ValueError: bad arguments, parameters, or a study made for another
            configuration.
        KeyboardInterrupt: stopped; the study and the recorded runs stay.
    """
    import optuna
    budget = tune.trials if trials is None else trials
    if isinstance(budget, bool) or not isinstance(budget, int) or budget < 1:
        raise ValueError(f"trials must be an integer >= 1, got {budget!r}")
    kind = sampler or tune.sampler
    if kind not in SAMPLERS:
        raise ValueError(f"sampler must be one of {list(SAMPLERS)}, got "
                         f"{kind!r}")
    seed = tune.seed if seed is None else seed
    base = copy.deepcopy(tune.overrides)
    if overrides:
        MergeInto(base, overrides)
    out = Path(out_dir) if out_dir is not None else DefaultTuneDir(
        tune.name, overrides, limit)
    out.mkdir(parents=True, exist_ok=True)
    url = storage or f"sqlite:///{(out / STUDY_FILE).resolve()}"
    CheckParams(tune, base)
    for entry in tune.objective:  # fails fast, before any trial
        entry.suite.SetSweep(entry.set_name, "tuning", limit, base).Runs()
    verbosity = optuna.logging.get_verbosity()
    optuna.logging.set_verbosity(optuna.logging.WARNING)  # (the bar)
    try:
        return _RunStudy(tune, out, url, budget, kind, seed, base, limit,
                         workers, scheduler, progress, run_fn, validate)
    finally:
        optuna.logging.set_verbosity(verbosity)


def _RunStudy(tune, out, url, budget, kind, seed, base, limit, workers,
              scheduler, progress, run_fn, validate) -> dict:
    """RunTune's study loop and result."""
    import optuna
    from optuna.trial import TrialState
    study = OpenStudy(tune, url, Fingerprint(tune, base, limit))
    if tune.enqueue_defaults and not study.get_trials(deepcopy=False):
        defaults = {path: value for path, value in DefaultValues(tune).items()
                    if next(p for p in tune.params if p.path == path
                            ).Contains(value)}
        if defaults:
            study.enqueue_trial(defaults, user_attrs={"defaults": True},
                                skip_if_exists=True)
    requeued = _RequeueInterrupted(study)
    if requeued:
        print(f"resuming: interrupted trial(s) {requeued} enqueued again",
              file=sys.stderr)
    from tqdm import tqdm
    states = _States(study)
    done = states[TrialState.COMPLETE]
    bar = tqdm(total=budget, initial=min(done, budget), desc=tune.name,
               unit="trial", file=sys.stderr, disable=not progress,
               dynamic_ncols=True)
    if done and done < budget:
        print(f"resuming: {done} of {budget} trials done in {url}",
              file=sys.stderr)
    study.sampler = _PerTrialSeedSampler(kind, seed, tune.startup_trials)
    objective = _Objective(tune, out, base, limit, workers, scheduler,
                           run_fn, bar if progress else None)
    try:
        while True:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                optuna.storages.fail_stale_trials(study)
            states = _States(study)
            done = states[TrialState.COMPLETE]
            running = states[TrialState.RUNNING]
            bar.update(max(0, min(done, budget) - bar.n))
            if done >= budget:
                break
            if done + running >= budget:  # the last ones run elsewhere
                bar.set_postfix_str(f"waiting for {running} trial(s) "
                                    f"running in other processes")
                time.sleep(_WAIT_POLL_S)
                continue
            study.optimize(objective, n_trials=1, catch=(),
                           gc_after_trial=False)
            best = study.best_trial
            last = study.get_trials(deepcopy=False)[-1]
            bar.set_postfix_str(f"best {best.value:.3f} (#{best.number})"
                                + (f", last {last.value:.3f}"
                                   if last.value is not None else ""))
    finally:
        bar.close()
    return FinishTune(study, tune, out, base, limit, workers, scheduler,
                      progress, run_fn, validate, url, kind, seed)


# ----------------------------------------------------------------------------
# The result.

def BestOverrides(study, tune: Tune) -> typing.Tuple[dict, typing.Any]:
    """(field path -> value of the best trial, the best trial)."""
    best = study.best_trial
    return {p.path: best.params[p.path] for p in tune.params
            if p.path in best.params}, best


def FormatBestYaml(params: dict, best, study_name: str, url: str) -> str:
    """``best.yaml``: a header saying where it came from, then the
    parameters as a nested scenario mapping."""
    header = (f"# cpg-drake tune: the best parameters of study "
              f"{study_name!r} ({url}),\n# trial {best.number}, objective "
              f"{best.value:.4f} on the tuning split.\n# Use: cpg-drake run "
              f"--scenario-text \"$(cat best.yaml)\"; cpg-drake validate "
              f"--overrides best.yaml\n")
    return header + yaml.dump(NestedOverrides(params), Dumper=_Dumper,
                              sort_keys=False, default_flow_style=False)


def SavePlots(study, out: Path) -> dict:
    """Optuna's optimization history and parameter importances as PNG
    (``optuna.visualization.matplotlib``, headless); name -> path, or
    ``<name>_error`` -> why it was not drawn."""
    import matplotlib
    if "matplotlib.pyplot" not in sys.modules:
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna
    from optuna.visualization import matplotlib as plots
    result = {}
    makers = {"optimization_history": plots.plot_optimization_history,
              "param_importances": plots.plot_param_importances}
    for name, make in makers.items():
        path = out / f"{name}.png"
        try:
            # Optuna's plots switch pyplot to the ggplot style: only here.
            with warnings.catch_warnings(), matplotlib.rc_context():
                warnings.simplefilter("ignore")  # ExperimentalWarning
                ax = make(study)
                figure = ax.figure if hasattr(ax, "figure") else \
                    ax.flat[0].figure
                figure.savefig(path, dpi=110, bbox_inches="tight")
            plt.close(figure)
            result[name] = str(path)
        except (ValueError, RuntimeError, ZeroDivisionError,
                IndexError, optuna.exceptions.OptunaError) as e:
            plt.close("all")
            result[f"{name}_error"] = f"{type(e).__name__}: {e}"
    return result


def FinishTune(study, tune: Tune, out: Path, overrides: dict,
               limit: typing.Optional[int], workers, scheduler,
               progress: bool, run_fn, validate: bool, url: str,
               sampler: str, seed: int) -> dict:
    """Writes ``best.yaml`` and the plots, validates the best parameters
    against the defaults (``validate``), writes the tune report."""
    from optuna.trial import TrialState
    from cpg_drake.studies.sweep.runner import OverridesDigest
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    if not complete:
        raise ValueError(f"the study {tune.name!r} has no completed trial")
    params, best = BestOverrides(study, tune)
    best_path = out / BEST_FILE
    WriteTextAtomic(best_path, FormatBestYaml(params, best, tune.name, url))
    plots = SavePlots(study, out)
    defaults_trial = next((t for t in complete if t.user_attrs.get(
        "defaults")), None)
    report = {
        "tune": tune.name, "source": tune.source, "storage": url,
        "sampler": sampler, "seed": seed, "limit": limit,
        "overrides": JsonSafe(overrides),
        "trials_complete": len(complete),
        "trials_total": len(study.get_trials(deepcopy=False)),
        "best": {"number": best.number, "value": best.value,
                 "params": params, "sets": best.user_attrs.get("sets")},
        "defaults_trial": ({"number": defaults_trial.number,
                            "value": defaults_trial.value,
                            "params": dict(defaults_trial.params),
                            "sets": defaults_trial.user_attrs.get("sets")}
                           if defaults_trial else None),
        "default_values": DefaultValues(tune),
        "params": {p.path: p.Describe() for p in tune.params},
        "objective": [[e.label, e.weight] for e in tune.objective],
        "score_weights": tune.score_weights,
        "best_yaml": str(best_path), "plots": plots, "validation": None,
        "example_scenario": tune.objective[0].suite.Set(
            tune.objective[0].set_name).base_scenario,
        "top_trials": [{"number": t.number, "value": t.value,
                        "params": dict(t.params)}
                       for t in sorted(complete, key=lambda t: -t.value)[:10]],
    }
    if validate:
        defaults_dir = out / "validation" / "defaults"
        tuned = copy.deepcopy(overrides)
        MergeInto(tuned, NestedOverrides(params))
        best_dir = out / "validation" / (
            f"best-{OverridesDigest(NestedOverrides(params))}")
        common = dict(split="validation", workers=workers,
                      scheduler=scheduler, limit=limit, progress=progress,
                      run_fn=run_fn, weights=tune.score_weights)
        untuned = RunValidate(tune.validate, defaults_dir,
                              overrides=overrides or None,
                              title=f"Tune {tune.name}: the defaults",
                              **common)
        tuned_report = RunValidate(tune.validate, best_dir, overrides=tuned,
                                   compare_dir=defaults_dir,
                                   title=f"Tune {tune.name}: trial "
                                         f"{best.number}'s parameters",
                                   **common)
        report["validation"] = {
            "defaults_dir": str(defaults_dir), "best_dir": str(best_dir),
            "sets": {}, "defaults_total": untuned["total"],
            "best_total": tuned_report["total"],
            "compare_total": tuned_report["compare"]["total"]}
        for suite_name, suite_data in tuned_report["suites"].items():
            for set_name, s in suite_data["sets"].items():
                label = f"{suite_name}:{set_name}"
                d = untuned["suites"][suite_name]["sets"][set_name]
                keep = ("runs", "completed", "successes", "errors",
                        "success_rate", "wilson95", "score")
                report["validation"]["sets"][label] = {
                    "defaults": {k: d[k] for k in keep},
                    "best": {k: s[k] for k in keep},
                    "flips": {k: v for k, v in tuned_report["compare"][
                        "sets"][label].items() if k != "flipped"}}
    WriteJsonAtomic(out / REPORT_JSON, JsonSafe(report))
    WriteTextAtomic(out / REPORT_MD, FormatTuneReport(report, out))
    report["report_md"] = str(out / REPORT_MD)
    return report


def _Score(value) -> str:
    return f"{value:.4f}" if isinstance(value, (int, float)) else "n/a"


def FormatTuneReport(report: dict, out: Path) -> str:
    """``tune_report.md``'s text."""
    best = report["best"]
    lines = [f"# Tune `{report['tune']}`", "",
             f"* source: `{report['source']}`" if report.get("source") else
             "* source: (in memory)",
             f"* study: `{report['tune']}` in `{report['storage']}`; "
             f"{report['trials_complete']} completed trials "
             f"({report['trials_total']} in all); sampler "
             f"{report['sampler']}, seed {report['seed']}",
             "* objective (maximised): the weighted mean over "
             + ", ".join(f"`{label}` (weight {w:g})"
                         for label, w in report["objective"])
             + f" of the mean run score on the tuning split (RunScore, "
               f"weights {json.dumps(report['score_weights'])})",
             f"* overrides on every run: "
             f"`{json.dumps(report['overrides'])}`"
             + (f"; at most {report['limit']} runs per set (--limit)"
                if report.get("limit") else ""),
             f"* **best: trial {best['number']}, objective "
             f"{_Score(best['value'])}**"
             + (f"; the defaults (trial {report['defaults_trial']['number']}"
                f"): {_Score(report['defaults_trial']['value'])}"
                if report.get("defaults_trial") else ""),
             "", "## Parameters", "",
             "| parameter | search space | default | best |",
             "|---|---|---|---|"]
    for path, space in report["params"].items():
        lines.append(f"| `{path}` | {space} | "
                     f"{FormatValue(report['default_values'].get(path))} | "
                     f"{FormatValue(best['params'].get(path))} |")
    lines += ["", f"`{report['best_yaml']}` holds them as scenario "
                  f"overrides:", "", "```sh",
              "cpg-drake run "
              + (f"--scenario {report['example_scenario']} "
                 if report.get("example_scenario") else "")
              + f"--scenario-text \"$(cat {report['best_yaml']})\"",
              f"cpg-drake validate --overrides {report['best_yaml']}",
              "```", ""]
    validation = report.get("validation")
    if validation:
        lines += ["## Validation split: the defaults against the best "
                  "parameters", "",
                  "Success rate over the completed runs with its count and "
                  "95% Wilson interval; score: the mean run score (as the "
                  "objective); flips: the same sampled scenario, success "
                  "→ failure and failure → success with the best "
                  "parameters.", "",
                  "| set | defaults | score | best | score | success → "
                  "failure | failure → success |",
                  "|---|---|---|---|---|---|---|"]
        rows = list(validation["sets"].items())
        for label, v in rows:
            lines.append(f"| {label} | {FormatRate(v['defaults'])} | "
                         f"{_Score(v['defaults']['score'])} | "
                         f"{FormatRate(v['best'])} | "
                         f"{_Score(v['best']['score'])} | "
                         f"{v['flips']['success_to_failure']} | "
                         f"{v['flips']['failure_to_success']} |")
        c = validation["compare_total"]
        lines += [f"| **all (pooled)** | "
                  f"{FormatRate(validation['defaults_total'])} | "
                  f"{_Score(validation['defaults_total']['score'])} | "
                  f"{FormatRate(validation['best_total'])} | "
                  f"{_Score(validation['best_total']['score'])} | "
                  f"{c['success_to_failure']} | {c['failure_to_success']} |",
                  "", f"Reports: `{validation['defaults_dir']}/report.md`, "
                      f"`{validation['best_dir']}/report.md` (with the "
                      f"flipped runs).", ""]
    plots = report.get("plots") or {}
    lines += ["## Optuna's plots", ""]
    for name in ("optimization_history", "param_importances"):
        if name in plots:
            lines += [f"![{name}]({Path(plots[name]).name})", ""]
        elif f"{name}_error" in plots:
            lines += [f"* {name}: not drawn ({plots[name + '_error']})", ""]
    lines += ["## Best trials", "",
              "| trial | objective | " + " | ".join(
                  f"`{p}`" for p in report["params"]) + " |",
              "|---|---|" + "---|" * len(report["params"])]
    for t in report["top_trials"]:
        lines.append(f"| {t['number']} | {_Score(t['value'])} | " + " | ".join(
            FormatValue(t["params"].get(p)) for p in report["params"]) + " |")
    lines.append("")
    return "\n".join(lines)

