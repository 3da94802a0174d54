"""``cpg-drake tune`` (``cpg_drake.studies.tune``): the tune file format, the
study's budget across runs (``--trials 2`` then ``--trials 3``: one study
of 3), the same proposals for the same seed, a run stopped inside a trial,
best.yaml and the tune report; and a tiny real study through the command
line.

Most tests inject ``_FakeRun``, whose run succeeds when the RPY gain is at
least 2 (and walks further the higher it is).
"""

import json
from pathlib import Path

import pytest
import yaml

from cpg_drake.cli import main as Cli
from cpg_drake.simulation.scenarios import LoadScenario
from cpg_drake.studies.tune import (DefaultTuneDir, DefaultValues, FindTune,
                                    NestedOverrides, ParseTune, RunTune,
                                    TrialSeed, CheckParams)
from cpg_drake.studies.validate import ReadOverrides, WilsonInterval

optuna = pytest.importorskip("optuna")

_CALLS = []

_SUITE = {
    "name": "tiny",
    "overrides": {"duration_s": 0.3},
    "splits": {"tuning": {"seed": 1, "fields": {
        "terrain.seed": {"integers": [100, 199]}}},
        "validation": {"seed": 2, "fields": {
            "terrain.seed": {"integers": [200, 299]}}}},
    "sets": {"speed": {"fields": {"speed_mps": {"uniform": [0.6, 1.0]}},
                       "samples": {"tuning": 3, "validation": 4}}},
}


def _FakeRun(scenario_yaml, run_dir, name):
    data = yaml.safe_load(scenario_yaml)
    k = data["reflexes"]["rpy"]["k_rpy"]
    _CALLS.append((data["terrain"]["seed"], k))
    success = k >= 2.0
    return {"success": success, "fell": not success,
            "failure_reason": None if success else
            f"fell: tilted {46 + k:.1f} deg",
            "progress_ratio": min(1.0, k / 4.0),
            "max_abs_roll_deg": 10.0 / k, "max_abs_pitch_deg": 1.0}


def _InterruptAtCall(n):
    def Run(scenario_yaml, run_dir, name):
        if len(_CALLS) == n:
            _CALLS.append("interrupt")
            raise KeyboardInterrupt
        return _FakeRun(scenario_yaml, run_dir, name)
    return Run


def _Tune(tmp_path, **changes):
    suite_file = tmp_path / "tiny.yaml"
    suite_file.write_text(yaml.safe_dump(_SUITE))
    data = {"name": "tiny_tune",
            "params": {"reflexes.rpy.k_rpy": {"float": [0.5, 5.0],
                                              "log": True},
                       "reflexes.collision.hold_s": {"float": [0.04, 0.2]},
                       "reflexes.collision.direction": {
                           "categorical": ["lift", "force"]},
                       "reflexes.rpy.deadband_deg": {"float": [0.1, 0.5],
                                                     "step": 0.1}},
            "objective": {"sets": [f"{suite_file}:speed"]},
            "startup_trials": 1, "seed": 3}
    data.update(changes)
    return ParseTune(data)


def _Params(study):
    return [(t.number, t.state.name, t.params)
            for t in study.get_trials(deepcopy=False)]


def _Load(out, name="tiny_tune"):
    return optuna.load_study(study_name=name,
                             storage=f"sqlite:///{out / 'study.db'}")


# ---------------------------------------------------------------------------
# The format.

def test_shipped_tune_file_parses_and_its_ranges_are_valid():
    tune = FindTune("reflex_gains")
    assert tune.name == "reflex_gains" and tune.sampler == "tpe"
    assert [e.label for e in tune.objective] == ["rock_bars:bars_2_6",
                                                 "push:sides"]
    assert [s.name for s, _ in tune.validate] == ["rock_bars", "push"]
    kinds = {p.path: p.kind for p in tune.params}
    assert kinds["reflexes.rpy.k_rpy"] == "float"
    assert kinds["reflexes.collision.direction"] == "categorical"
    assert next(p for p in tune.params
                if p.path == "reflexes.rpy.k_rpy").log
    CheckParams(tune)
    for param in tune.params:   # the defaults trial has every default
        assert param.Contains(DefaultValues(tune)[param.path]), param.path


def test_the_default_controller_tune_file_searches_its_modules():
    tune = FindTune("controller_gains")
    assert [e.label for e in tune.objective] == [
        "rock_bars:bars_2_6", "push:directions", "flat:trot"]
    CheckParams(tune)
    from cpg_drake.simulation.scenarios import LoadScenario
    scenario = LoadScenario()
    defaults = DefaultValues(tune)
    for param in tune.params:   # every searched module is on by default
        assert param.Contains(defaults[param.path]), param.path
        module = scenario
        for name in param.path.split(".")[:-1]:
            module = getattr(module, name)
        assert module.enabled, param.path


@pytest.mark.parametrize("change, message", [
    ({"params": {}}, "params must map"),
    ({"params": {"reflexes.rpy.k_rpy": {"float": [5, 1]}}}, "lo < hi"),
    ({"params": {"reflexes.rpy.k_rpy": {"float": [0, 1], "log": True}}},
     "log scale needs lo > 0"),
    ({"params": {"reflexes.rpy.k_rpy": {"uniform": [1, 2]}}},
     "exactly one of"),
    ({"params": {"pushes.0.force_N": {"float": [1, 2]}}}, "inside a list"),
    ({"params": {"speed_mps": {"float": [0.5, 1.0]}}}, "is sampled by"),
    ({"params": {"reflexes.rpy": {"categorical": [{}]}},
      "objective": {"sets": []}}, "categorical values|objective must"),
    ({"objective": {"sets": ["nope:x"]}}, "not a shipped suite"),
    ({"sampler": "grid"}, "sampler must be one of"),
    ({"objective": {"sets": ["push:sides"], "weights": {"speed": 1}}},
     "unknown key"),
])
def test_bad_tune_files_are_rejected(tmp_path, change, message):
    with pytest.raises(ValueError, match=message):
        _Tune(tmp_path, **change)


def test_param_ranges_are_checked_against_the_scenario(tmp_path):
    tune = _Tune(tmp_path, params={"reflexes.rpy.retract_gain": {
        "float": [0.5, 1.5]}})
    with pytest.raises(ValueError, match="retract_gain' = 1.5 does not make "
                                         "a valid scenario"):
        CheckParams(tune)


def test_nested_overrides_and_default_dir():
    assert NestedOverrides({"reflexes.rpy.k_rpy": 2.0,
                            "reflexes.rpy.enabled": True,
                            "heading.heading_gain_per_s": 3.0}) == {
        "reflexes": {"rpy": {"k_rpy": 2.0, "enabled": True}},
        "heading": {"heading_gain_per_s": 3.0}}
    assert DefaultTuneDir("x") == Path("out/tune/x")
    smoke = DefaultTuneDir("x", {"duration_s": 0.5}, 1)
    assert smoke.parent == Path("out/tune") and smoke.name.startswith("x-")
    assert smoke != DefaultTuneDir("x", {"duration_s": 0.5}, 2)
    assert TrialSeed(0, 1) != TrialSeed(0, 2) != TrialSeed(1, 2)


# ---------------------------------------------------------------------------
# The study.

def test_trials_is_the_study_total_and_resume_proposes_the_same(tmp_path):
    tune = _Tune(tmp_path)
    _CALLS.clear()
    first = tmp_path / "resumed"
    RunTune(tune, first, trials=2, workers=0, run_fn=_FakeRun,
            progress=False, validate=False)
    assert len(_CALLS) == 2 * 3
    assert [s for _, s, _ in _Params(_Load(first))] == ["COMPLETE"] * 2
    report = RunTune(tune, first, trials=3, workers=0, run_fn=_FakeRun,
                     progress=False, validate=False)
    assert len(_CALLS) == 3 * 3
    study = _Load(first)
    assert len(optuna.get_all_study_names(
        f"sqlite:///{first / 'study.db'}")) == 1
    assert [s for _, s, _ in _Params(study)] == ["COMPLETE"] * 3
    assert report["trials_complete"] == 3
    # A study that has its trials runs no more.
    RunTune(tune, first, trials=2, workers=0, run_fn=_FakeRun,
            progress=False, validate=False)
    assert len(_CALLS) == 9 and len(_Load(first).trials) == 3
    # Trial 0 is the defaults.
    trial0 = study.trials[0]
    assert trial0.user_attrs["defaults"]
    assert trial0.params == DefaultValues(tune)
    # One uninterrupted run with the same seed proposes the same trials
    # (past the 1 random startup trial, TPE's too).
    once = tmp_path / "once"
    RunTune(tune, once, trials=3, workers=0, run_fn=_FakeRun,
            progress=False, validate=False)
    assert _Params(_Load(once)) == _Params(study)
    other = tmp_path / "other_seed"
    RunTune(tune, other, trials=3, workers=0, run_fn=_FakeRun,
            progress=False, validate=False, seed=4)
    params = _Params(_Load(other))
    assert params[0] == _Params(study)[0]          # the defaults
    assert params[1:] != _Params(study)[1:]
    # Each trial's runs went through the sweep runner.
    for number in range(3):
        lines = (first / "trials" / str(number) / "tiny" / "speed" /
                 "results.jsonl").read_text().splitlines()
        assert len(lines) == 3
        assert json.loads((first / "trials" / str(number) /
                           "trial.json").read_text())["number"] == number
    # Scores: the mean over runs of success + margins, in [0, 1].
    for trial in study.trials:
        k = trial.params["reflexes.rpy.k_rpy"]
        success = 1.0 if k >= 2 else 0.0
        expected = (success + 0.5 * min(1, k / 4) +
                    0.5 * (1 - max(10 / k, 1) / 45)) / 2
        assert trial.value == pytest.approx(expected)


def test_cmaes_sampler_is_reproducible_too(tmp_path):
    tune = _Tune(tmp_path, params={"reflexes.rpy.k_rpy": {"float": [0.5,
                                                                    5.0]},
                                   "reflexes.collision.hold_s": {
                                       "float": [0.04, 0.2]}})
    runs = []
    for name in ("a", "b"):
        RunTune(tune, tmp_path / name, trials=4, workers=0, run_fn=_FakeRun,
                progress=False, validate=False, sampler="cmaes")
        runs.append(_Params(_Load(tmp_path / name)))
    assert runs[0] == runs[1] and len(runs[0]) == 4
    assert len({t[2]["reflexes.rpy.k_rpy"] for t in runs[0]}) == 4


def test_a_stopped_run_keeps_the_study_and_resumes(tmp_path):
    tune = _Tune(tmp_path)
    out = tmp_path / "stopped"
    _CALLS.clear()
    # Trial 0 (3 runs), then trial 1 is stopped after its first run.
    with pytest.raises(KeyboardInterrupt):
        RunTune(tune, out, trials=3, workers=0, run_fn=_InterruptAtCall(4),
                progress=False, validate=False)
    study = _Load(out)   # readable
    states = [(t.number, t.state.name) for t in study.trials]
    assert states == [(0, "COMPLETE"), (1, "FAIL")]
    assert study.trials[1].user_attrs["interrupted"]
    stopped = out / "trials" / "1" / "tiny" / "speed" / "results.jsonl"
    assert len(stopped.read_text().splitlines()) == 1   # readable, too
    stopped_params = study.trials[1].params
    # The next run runs the stopped trial again (its recorded run is not
    # run again), then one more.
    _CALLS.clear()
    RunTune(tune, out, trials=3, workers=0, run_fn=_FakeRun, progress=False,
            validate=False)
    study = _Load(out)
    assert [(t.number, t.state.name) for t in study.trials] == [
        (0, "COMPLETE"), (1, "FAIL"), (2, "COMPLETE"), (3, "COMPLETE")]
    assert study.trials[2].params == stopped_params
    assert study.trials[2].user_attrs["retry_of"] == 1
    assert len(_CALLS) == 2 + 3
    assert len(_Load(out).get_trials(states=(
        optuna.trial.TrialState.COMPLETE,))) == 3


def test_another_configuration_is_refused(tmp_path):
    tune = _Tune(tmp_path)
    out = tmp_path / "t"
    RunTune(tune, out, trials=1, workers=0, run_fn=_FakeRun, progress=False,
            validate=False)
    with pytest.raises(ValueError, match="another tune configuration"):
        RunTune(tune, out, trials=2, workers=0, run_fn=_FakeRun,
                progress=False, validate=False, limit=2)
    with pytest.raises(ValueError, match="another tune configuration"):
        RunTune(_Tune(tmp_path, params={"reflexes.rpy.k_rpy": {
            "float": [0.5, 4.0]}}), out, trials=2, workers=0,
            run_fn=_FakeRun, progress=False, validate=False)


def test_best_yaml_plots_and_the_validation_report(tmp_path):
    tune = _Tune(tmp_path, params={"reflexes.rpy.k_rpy": {
        "float": [0.5, 5.0], "log": True}}, startup_trials=2)
    out = tmp_path / "full"
    _CALLS.clear()
    report = RunTune(tune, out, trials=4, workers=0, run_fn=_FakeRun,
                     progress=False)
    # 4 trials x 3 tuning runs, then 4 validation runs, twice.
    assert len(_CALLS) == 4 * 3 + 2 * 4
    best_k = report["best"]["params"]["reflexes.rpy.k_rpy"]
    text = (out / "best.yaml").read_text()
    assert text.startswith("# cpg-drake tune: the best parameters")
    assert ReadOverrides(str(out / "best.yaml")) == {
        "reflexes": {"rpy": {"k_rpy": best_k}}}
    assert LoadScenario(scenario_text=text).reflexes.rpy.k_rpy == best_k
    for name in ("optimization_history.png", "param_importances.png"):
        assert (out / name).read_bytes()[:4] == b"\x89PNG", report["plots"]
    v = report["validation"]["sets"]["tiny:speed"]
    defaults_ok = 4 if DefaultValues(tune)["reflexes.rpy.k_rpy"] >= 2 else 0
    assert v["defaults"]["successes"] == defaults_ok
    best_ok = 4 if best_k >= 2 else 0
    assert v["best"]["successes"] == best_ok
    assert v["best"]["wilson95"] == pytest.approx(list(WilsonInterval(
        best_ok, 4)))
    md = (out / "tune_report.md").read_text()
    assert "## Validation split: the defaults against the best parameters" \
        in md
    lo, hi = WilsonInterval(best_ok, 4)
    assert f"({best_ok}/4) [{100 * lo:.1f}, {100 * hi:.1f}]" in md
    assert "![optimization_history](optimization_history.png)" in md
    assert (out / "validation" / "defaults" / "report.md").exists()
    best_dirs = list((out / "validation").glob("best-*"))
    assert len(best_dirs) == 1 and (best_dirs[0] / "report.md").exists()
    assert json.loads((out / "tune_report.json").read_text())["best"][
        "number"] == report["best"]["number"]


# ---------------------------------------------------------------------------
# Real runs through the command line.

def test_tune_cli_real_runs(tmp_path, capsys):
    suite_file = tmp_path / "tiny.yaml"
    data = json.loads(json.dumps(_SUITE))
    suite_file.write_text(yaml.safe_dump(data))
    tune_file = tmp_path / "k.yaml"
    tune_file.write_text(yaml.safe_dump({
        "name": "k", "params": {"reflexes.rpy.k_rpy": {"float": [2.0, 4.0]}},
        "objective": {"sets": [f"{suite_file}:speed"]}}))
    out = tmp_path / "k"
    code = Cli(["tune", str(tune_file), "--trials", "2", "--limit", "1",
                "--workers", "0", "--out", str(out), "--no-progress"])
    printed = capsys.readouterr()
    assert code == 0, printed
    assert "k: 2 trials; best trial" in printed.out
    assert "tiny:speed: 100.0% (1/1) [20.7, 100.0] -> 100.0% (1/1)" in \
        printed.out
    assert (out / "best.yaml").exists() and (out / "tune_report.md").exists()
    records = [json.loads(line) for line in (
        out / "trials" / "1" / "tiny" / "speed" / "results.jsonl"
    ).read_text().splitlines()]
    assert records[0]["status"] == "ok"
    assert records[0]["metrics"]["sim_time_s"] == pytest.approx(0.3,
                                                                abs=0.011)
    assert Cli(["tune", "nope"]) == 2
    assert "not a shipped one" in capsys.readouterr().err
