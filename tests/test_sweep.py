"""Sweeps: parsing and expansion, field paths, resume, failure and crash
isolation (local pool and a real Dask LocalCluster), the results file, the
summary and heat maps, and a few real (0.3 s) runs.

Most tests inject ``_FakeRun`` (no simulation): it reads the scenario YAML
and behaves according to the scenario's ``terrain.seed``.
"""

import json
import multiprocessing
import os
import signal
import threading
import time
from pathlib import Path

import pytest
import yaml

from cpg_drake.simulation.scenarios import Scenario

from cpg_drake.cli import main as Cli
from cpg_drake.simulation.fields import ParseFieldPath, SetField
from cpg_drake.studies.sweep import backends
from cpg_drake.studies.sweep.backends import WorkerStartError
from cpg_drake.studies.sweep.report import SummarizeSweep
from cpg_drake.studies.sweep.results import (AppendResult, LatestResults,
                                             ReadResults)
from cpg_drake.studies.sweep.runner import DefaultOutDir, RunSweep
from cpg_drake.studies.sweep.spec import (LoadSweep, ParseSweep, RunId,
                                          ShippedSweepsDir)

SEED_RAISES = 7
SEED_CRASHES = 13
SEED_HANGS = 99
SEED_SEGFAULTS = 11
_CALLS = []


def _FakeRun(scenario_yaml, run_dir, name):
    """A stand-in for RunScenarioYaml: fast, and it fails on purpose."""
    data = yaml.safe_load(scenario_yaml)
    seed, speed = data["terrain"]["seed"], data["speed_mps"]
    _CALLS.append((seed, speed))
    if seed == SEED_CRASHES:
        os._exit(1)  # the worker process dies
    if seed == SEED_SEGFAULTS:
        os.kill(os.getpid(), signal.SIGSEGV)  # as a crash in C++ would
    if seed == SEED_RAISES:
        raise RuntimeError("deliberate failure")
    if seed == SEED_HANGS:
        time.sleep(60)
    success = speed < 0.45 or seed % 2 == 0
    return {"success": success, "fell": not success,
            "failure_reason": None if success else
            f"fell: tilted {40 + seed} deg at t = {0.1 * seed:.2f} s",
            "distance_m": speed * data["duration_s"],
            "nan_metric": float("nan")}


def _Sweep(fields, **extra):
    data = {"name": "test", "overrides": {"duration_s": 0.3},
            "fields": fields}
    data.update(extra)
    return ParseSweep(data)


def _Lines(path):
    return path.read_text().splitlines()


# ---------------------------------------------------------------------------
# Parsing and expansion.

def test_shipped_sweeps_parse():
    flat = LoadSweep(ShippedSweepsDir() / "example_flat.yaml")
    assert flat.name == "example_flat" and flat.mode == "grid"
    assert flat.Points() == [
        {"speed_mps": 0.3, "cpg.gait": "trot"},
        {"speed_mps": 0.3, "cpg.gait": "walk"},
        {"speed_mps": 0.5, "cpg.gait": "trot"},
        {"speed_mps": 0.5, "cpg.gait": "walk"}]
    runs = flat.Runs()   # resolves and validates every run
    assert len({r.run_id for r in runs}) == 4
    assert [r.run_id for r in flat.Runs()] == [r.run_id for r in runs]
    loaded = yaml.safe_load(runs[1].scenario_yaml)
    assert loaded["cpg"]["gait"] == "walk" and loaded["speed_mps"] == 0.3
    assert loaded["duration_s"] == 1.0 and loaded["cpg"]["startup_s"] == 0.5

    push = LoadSweep(ShippedSweepsDir() / "push_robustness.yaml")
    assert push.base_scenario == "push_2000N"
    assert len(push.Points()) == 6 * 8 * 4
    assert push.axes == ["pushes.0.force_N", "pushes.0.direction_deg"]
    bars = LoadSweep(ShippedSweepsDir() / "rock_bar_robustness.yaml")
    assert bars.base_scenario == "rock_bars"
    assert len(bars.Points()) == 60
    assert bars.axes == ["terrain.bar_height_max_m", "terrain.seed"]


def test_grid_is_the_product_last_field_fastest():
    sweep = _Sweep({"speed_mps": [0.3, 0.5], "cpg.gait": ["trot", "walk"],
                    "terrain.seed": {"linspace": [0, 2, 3]}})
    points = sweep.Points()
    assert len(points) == 12
    assert points[0] == {"speed_mps": 0.3, "cpg.gait": "trot", "terrain.seed": 0}
    assert points[1] == {"speed_mps": 0.3, "cpg.gait": "trot", "terrain.seed": 1}
    assert points[3]["cpg.gait"] == "walk"
    assert points[6]["speed_mps"] == 0.5
    assert sweep.axes == ["speed_mps", "cpg.gait"]
    lin = _Sweep({"speed_mps": {"linspace": [0.1, 0.3, 3]}})
    assert [p["speed_mps"] for p in lin.Points()] == [0.1, 0.2, 0.3]


def test_random_sampling_is_seeded_and_reproducible():
    fields = {"speed_mps": {"uniform": [0.2, 0.6]},
              "terrain.seed": {"integers": [0, 3]},
              "cpg.gait": {"choice": ["trot", "walk"]},
              "cpg.step_height_m": [0.06, 0.08]}        # a plain list = choice
    a = _Sweep(fields, mode="random", samples=40, seed=5).Points()
    b = _Sweep(fields, mode="random", samples=40, seed=5).Points()
    c = _Sweep(fields, mode="random", samples=40, seed=6).Points()
    assert a == b and a != c
    assert all(0.2 <= p["speed_mps"] <= 0.6 for p in a)
    assert {p["terrain.seed"] for p in a} == {0, 1, 2, 3}   # ends included
    assert {p["cpg.gait"] for p in a} == {"trot", "walk"}
    assert {p["cpg.step_height_m"] for p in a} == {0.06, 0.08}
    # More samples extend the list; the first ones stay.
    assert _Sweep(fields, mode="random", samples=50, seed=5).Points()[:40] \
        == a
    # Duplicate points get distinct run ids (the sample number is in it).
    sweep = _Sweep({"cpg.gait": {"choice": ["trot"]}}, mode="random",
                   samples=3)
    assert len({r.run_id for r in sweep.Runs()}) == 3


@pytest.mark.parametrize("data, message", [
    ({"fields": {"speed_mps": [1]}, "modee": "grid"}, "unknown sweep key"),
    ({"fields": {}}, "fields must map"),
    ({"fields": {"speed_mps": [1]}, "mode": "latin"}, "mode must be one of"),
    ({"fields": {"speed_mps": []}}, "'speed_mps': the list of values is "
                                    "empty"),
    ({"fields": {"speed_mps": [0.5, 0.5]}}, "listed twice"),
    ({"fields": {"speed_mps": {"uniform": [0, 1]}}}, "not allowed in grid"),
    ({"fields": {"speed_mps": {"uniform": [1, 0]}}, "mode": "random",
      "samples": 2}, "lo <= hi"),
    ({"fields": {"terrain.seed": {"integers": [0, 1.5]}}, "mode": "random",
      "samples": 2}, "integers hi must be an integer"),
    ({"fields": {"speed_mps": [1]}, "mode": "random"}, "needs samples"),
    ({"fields": {"speed_mps": [1]}, "samples": 3}, "only for mode: random"),
    ({"fields": {"speed_mps": [1]}, "axes": ["terrain.seed"]}, "not a swept field"),
    ({"fields": {"pushes.0.force_N": [1], "pushes[0].force_N": [2]}},
     "overlap"),
    ({"fields": {"terrain": [{}], "terrain.seed": [1]}}, "overlap"),
    ({"fields": {"speed_mps..x": [1]}}, "malformed"),
    ({"fields": {"speed_mps": [1]}, "base_scenario_file": "x.yaml"},
     "needs base_scenario"),
    ({"fields": {"speed_mps": [1]}, "timeout_s": 0}, "timeout_s must be"),
    ("[1, 2]", "must be a YAML mapping"),
    ("{fields: [", "not valid YAML"),
])
def test_bad_sweeps_are_rejected_with_the_problem_named(data, message):
    with pytest.raises(ValueError, match=message):
        ParseSweep(data)


def test_load_sweep_errors_name_the_file(tmp_path):
    with pytest.raises(ValueError, match="sweep file not found"):
        LoadSweep(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("fields: {speed_mps: [1]}\nmode: nope\n")
    with pytest.raises(ValueError, match="bad.yaml: mode must be"):
        LoadSweep(bad)


# ---------------------------------------------------------------------------
# Field paths.

def test_field_paths_parse_and_set():
    assert ParseFieldPath("pushes.0.force_N") == ("pushes", 0, "force_N")
    assert ParseFieldPath("pushes[0].force_N") == ("pushes", 0, "force_N")
    assert ParseFieldPath("reflexes.rpy.enabled") == ("reflexes", "rpy",
                                                      "enabled")
    data = {"cpg": {"gait": "trot", "startup_s": 1.5}, "pushes": [{}]}
    SetField(data, "cpg.gait", "walk")
    # An unset field is found in the schema.
    SetField(data, "pushes[0].force_N", 100.0, schema=Scenario)
    SetField(data, "cpg", {"startup_s": 0.5})     # mappings merge
    assert data == {"cpg": {"gait": "walk", "startup_s": 0.5},
                    "pushes": [{"force_N": 100.0}]}
    with pytest.raises(ValueError, match=r"'cpg.gaitt': cpg has no field "
                                         r"'gaitt'; its fields are"):
        SetField(data, "cpg.gaitt", "walk")
    with pytest.raises(ValueError, match=r"pushes has 1 entry, so there is "
                                         r"no pushes\[1\]"):
        SetField(data, "pushes.1.force_N", 1.0)
    with pytest.raises(ValueError, match="not a list"):
        SetField(data, "cpg.0", 1.0)


def test_paths_resolve_against_the_scenario(tmp_path):
    # No pushes in the defaults: a clear error naming the path.
    with pytest.raises(ValueError, match=r"'pushes.0.force_N': pushes has 0 "
                                         r"entries"):
        _Sweep({"pushes.0.force_N": [100.0]}).Runs()
    with pytest.raises(ValueError, match="has no field 'speed'"):
        _Sweep({"speed": [1.0]}).Runs()
    # With one push under overrides; gait_phase is optional and left out of
    # the dump while unset, but it is a field: it can be swept.
    sweep = _Sweep({"pushes[0].force_N": [100.0, 200.0],
                    "pushes.0.gait_phase": [None, 0.5]},
                   overrides={"duration_s": 0.3,
                              "pushes": [{"time_s": 0.1}]})
    runs = sweep.Runs()
    pushes = [yaml.safe_load(r.scenario_yaml)["pushes"][0] for r in runs]
    assert [p["force_N"] for p in pushes] == [100.0, 100.0, 200.0, 200.0]
    assert [p.get("gait_phase") for p in pushes] == [None, 0.5, None, 0.5]
    assert pushes[0]["time_s"] == 0.1
    # A base scenario from a file, relative to the sweep file.
    (tmp_path / "mine.yaml").write_text(
        "slow: {speed_mps: 0.2, duration_s: 2.0}\n")
    (tmp_path / "s.yaml").write_text(
        "base_scenario: slow\nbase_scenario_file: mine.yaml\n"
        "fields: {terrain.seed: [1, 2]}\n")
    runs = LoadSweep(tmp_path / "s.yaml").Runs()
    assert yaml.safe_load(runs[0].scenario_yaml)["speed_mps"] == 0.2
    unknown = ParseSweep({"base_scenario": "no_such_scenario",
                          "fields": {"terrain.seed": [1]}})
    assert unknown.Points() == [{"terrain.seed": 1}]      # parsing needs no scenario
    with pytest.raises(ValueError, match="unknown scenario "
                                         "'no_such_scenario'"):
        unknown.Runs()


def test_a_gait_set_by_overrides_or_a_point_brings_its_controller():
    from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario
    # As `cpg-drake run --scenario push_2000N --scenario-text "{cpg: {gait:
    # bound}}"`: the bound's own controller (models/presets/next.yaml) is
    # the defaults, not the trot's settings of the named scenario.
    bound = DumpScenario(LoadScenario(None, "push_2000N",
                                      "{cpg: {gait: bound}}"))
    trot = DumpScenario(LoadScenario(None, "push_2000N"))
    assert bound != trot.replace("gait: trot", "gait: bound")
    by_overrides = ParseSweep({"base_scenario": "push_2000N",
                               "overrides": {"cpg": {"gait": "bound"}},
                               "fields": {"terrain.seed": [1]}}).Runs()
    by_point = ParseSweep({"base_scenario": "push_2000N",
                           "fields": {"cpg.gait": ["trot", "bound"]}}).Runs()
    for text in (by_overrides[0].scenario_yaml, by_point[1].scenario_yaml):
        data = yaml.safe_load(text)
        assert data["cpg"]["gait"] == "bound"
        assert data["reflexes"]["contact_phase"]["push_cadence_factor"] == 0
        assert data["reflexes"]["foot_placement"]["max_step_m"] == 0.25
    assert by_point[1].scenario_yaml == bound
    assert by_point[0].scenario_yaml == trot
    data = yaml.safe_load(trot)
    assert data["reflexes"]["contact_phase"]["push_cadence_factor"] == 1.0


def test_a_bad_value_fails_fast_before_any_run(tmp_path):
    _CALLS.clear()
    sweep = _Sweep({"speed_mps": [0.5, 5.0]})
    with pytest.raises(ValueError, match=r"point \{speed_mps: 5\}: "
                                         r"speed_mps = 5.0 is out of range"):
        RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun,
                 progress=False)
    with pytest.raises(ValueError, match="overrides: .*duration_s"):
        RunSweep(_Sweep({"terrain.seed": [1]}, overrides={"duration_s": -1}),
                 tmp_path, workers=0, run_fn=_FakeRun, progress=False)
    assert _CALLS == [] and not (tmp_path / "results.jsonl").exists()
    with pytest.raises(ValueError, match="module-level function"):
        RunSweep(_Sweep({"terrain.seed": [1]}), tmp_path, workers=1,
                 run_fn=lambda *args: {}, progress=False)
    with pytest.raises(ValueError, match="not both"):
        RunSweep(_Sweep({"terrain.seed": [1]}), tmp_path, workers=1,
                 scheduler="tcp://127.0.0.1:1", progress=False)


# ---------------------------------------------------------------------------
# results.jsonl, resume.

def test_resume_skips_done_runs_and_retries_failed_on_request(tmp_path,
                                                              capsys):
    _CALLS.clear()
    sweep = _Sweep({"speed_mps": [0.3, 0.5], "terrain.seed": [0, 1, SEED_RAISES]})
    results = RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun)
    assert "failures=" in capsys.readouterr().err     # the tqdm bar
    assert len(_CALLS) == 6 and len(results) == 6
    assert [r["index"] for r in results] == list(range(6))
    lines = _Lines(tmp_path / "results.jsonl")
    assert len(lines) == 6
    records = [json.loads(line) for line in lines]     # strict JSON lines
    by_point = {(r["point"]["speed_mps"], r["point"]["terrain.seed"]): r
                for r in records}
    failed = by_point[(0.3, SEED_RAISES)]
    assert failed["status"] == "failed" and not failed["success"]
    assert "RuntimeError: deliberate failure" in failed["error"]
    assert failed["traceback_tail"]
    ok = by_point[(0.5, 1)]
    assert ok["status"] == "ok" and not ok["success"]
    assert ok["failure_reason"].startswith("fell: tilted")
    assert ok["metrics"]["nan_metric"] is None         # NaN -> null
    assert ok["pid"] == os.getpid() and ok["backend"] == "in-process"
    assert by_point[(0.3, 0)]["success"]
    assert yaml.safe_load(ok["scenario_yaml"])["speed_mps"] == 0.5
    assert ok["run_id"] == RunId(ok["scenario_yaml"], ok["point"])

    _CALLS.clear()
    again = RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun,
                     progress=False)
    assert _CALLS == [] and len(_Lines(tmp_path / "results.jsonl")) == 6
    assert [r["run_id"] for r in again] == [r["run_id"] for r in results]
    results_file = tmp_path / "results.jsonl"
    assert capsys.readouterr().err == (
        f"resuming: 6 of 6 runs already in {results_file}; nothing to "
        f"run\n")

    RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun, progress=False,
             retry_failed=True)
    assert sorted(_CALLS) == [(SEED_RAISES, 0.3), (SEED_RAISES, 0.5)]
    assert len(_Lines(tmp_path / "results.jsonl")) == 8
    assert f"resuming: 4 of 6 runs already in {results_file}; 2 failed or " \
           f"crashed runs run again\n" in capsys.readouterr().err

    # A bigger sweep in the same directory runs only the new points.
    _CALLS.clear()
    bigger = _Sweep({"speed_mps": [0.3, 0.5, 0.4],
                     "terrain.seed": [0, 1, SEED_RAISES]})
    RunSweep(bigger, tmp_path, workers=0, run_fn=_FakeRun, progress=False)
    assert sorted(_CALLS) == [(0, 0.4), (1, 0.4), (SEED_RAISES, 0.4)]
    assert f"resuming: 6 of 9 runs already in {results_file}\n" in \
        capsys.readouterr().err


def test_a_fresh_sweep_says_nothing_about_resuming(tmp_path, capsys):
    RunSweep(_Sweep({"terrain.seed": [0, 2]}), tmp_path, workers=0,
             run_fn=_FakeRun, progress=False)
    assert "resuming" not in capsys.readouterr().err


def test_sweeps_with_other_overrides_do_not_mix(tmp_path, capsys):
    fields = {"speed_mps": [0.3, 0.5], "terrain.seed": [0, 1]}
    short = _Sweep(fields, overrides={"duration_s": 0.3})
    longer = _Sweep(fields, overrides={"duration_s": 0.4})
    # Other overrides, other scenarios: other run ids.
    assert not {r.run_id for r in short.Runs()} & \
        {r.run_id for r in longer.Runs()}
    # Into one directory: the second runs everything anew, and its summary
    # counts its own runs only (the file holds both).
    RunSweep(short, tmp_path, workers=0, run_fn=_FakeRun, progress=False)
    _CALLS.clear()
    results = RunSweep(longer, tmp_path, workers=0, run_fn=_FakeRun,
                       progress=False)
    assert len(_CALLS) == 4 and len(results) == 4
    assert "resuming" not in capsys.readouterr().err
    assert len(_Lines(tmp_path / "results.jsonl")) == 8
    assert {yaml.safe_load(r["scenario_yaml"])["duration_s"]
            for r in results} == {0.4}
    summary = (tmp_path / "summary.md").read_text()
    assert "runs recorded: 4 of 4\n" in summary
    assert '* overrides: `{"duration_s": 0.4}`' in summary
    stats = json.loads((tmp_path / "summary.json").read_text())
    assert stats["runs_recorded"] == 4
    assert sum(t["runs"] for t in stats["per_field"]["speed_mps"].values()) \
        == 4
    # A summary from the file, limited to one sweep's runs.
    out = tmp_path / "short"
    stats = SummarizeSweep(ReadResults(tmp_path / "results.jsonl"), out,
                           short, run_ids=[r.run_id for r in short.Runs()])
    assert stats["runs_recorded"] == 4 and stats["runs_pending"] == 0
    # And by default, the command line keeps them in separate directories.
    assert DefaultOutDir("test") == DefaultOutDir("test", {}) == \
        Path("out/sweeps/test")
    a = DefaultOutDir("test", {"duration_s": 0.3})
    b = DefaultOutDir("test", {"duration_s": 0.4})
    assert a != b and a.parent == b.parent == Path("out/sweeps")
    assert a.name.startswith("test-") and a == DefaultOutDir(
        "test", {"duration_s": 0.3})


def test_results_file_tolerates_a_truncated_last_line(tmp_path):
    path = tmp_path / "results.jsonl"
    AppendResult(path, {"run_id": "a", "status": "ok"})
    AppendResult(path, {"run_id": "b", "status": "ok"})
    with open(path, "ab") as f:
        f.write(b'{"run_id": "c", "sta')            # killed mid-write
    with pytest.warns(UserWarning, match="truncated last line"):
        records = ReadResults(path)
    assert [r["run_id"] for r in records] == ["a", "b"]
    assert list(LatestResults(records)) == ["a", "b"]
    assert ReadResults(tmp_path / "missing.jsonl") == []

    # A sweep into that directory cuts the partial line before appending.
    _CALLS.clear()
    sweep = _Sweep({"terrain.seed": [0, 2]})
    with pytest.warns(UserWarning, match="cutting off a truncated"):
        RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun,
                 progress=False)
    lines = _Lines(path)
    assert len(lines) == 4 and all(json.loads(line) for line in lines)
    assert len(_CALLS) == 2


# ---------------------------------------------------------------------------
# The local process pool: failures, crashes and timeouts are isolated.

def test_local_pool_records_failures_crashes_and_timeouts(tmp_path):
    sweep = _Sweep({"terrain.seed": [0, SEED_CRASHES, 2, SEED_RAISES,
                                     SEED_HANGS, 4, SEED_SEGFAULTS, 6]},
                   timeout_s=3.0)
    start = time.perf_counter()
    results = RunSweep(sweep, tmp_path, workers=2, run_fn=_FakeRun,
                       progress=False)
    assert time.perf_counter() - start < 30
    by_seed = {r["point"]["terrain.seed"]: r for r in results}
    assert len(by_seed) == 8
    crashed = by_seed[SEED_CRASHES]
    assert crashed["status"] == "crashed" and not crashed["success"]
    assert "exit code 1" in crashed["error"]
    assert crashed["pid"] != os.getpid() and crashed["wall_time_s"] < 2.0
    segfault = by_seed[SEED_SEGFAULTS]
    assert segfault["status"] == "crashed"
    assert "killed by SIGSEGV" in segfault["error"]
    assert by_seed[SEED_RAISES]["status"] == "failed"
    assert "deliberate failure" in by_seed[SEED_RAISES]["error"]
    hung = by_seed[SEED_HANGS]
    assert hung["status"] == "crashed"
    assert hung["error"] == "timed out after 3 s (the worker was killed)"
    assert 3.0 <= hung["wall_time_s"] < 10.0
    for seed in (0, 2, 4, 6):
        assert by_seed[seed]["status"] == "ok" and by_seed[seed]["success"]
        assert by_seed[seed]["backend"] == "local"
        assert by_seed[seed]["pid"] != os.getpid()
    assert len(_Lines(tmp_path / "results.jsonl")) == 8
    # The workers' output, and which run each had.
    log = (tmp_path / "workers.log").read_text()
    assert f"worker pid {crashed['pid']}: test[1] ({crashed['run_id']})" \
        in log
    summary = (tmp_path / "summary.md").read_text()
    assert "crashed (worker died or timed out): 3" in summary
    assert "failed (exception): 1" in summary


@pytest.mark.parametrize("workers", [1, 2])
def test_a_worker_that_cannot_start_stops_the_sweep(tmp_path, monkeypatch,
                                                    workers):
    # As when a script calls RunSweep without the __main__ guard, or the
    # workers' environment is broken: not the runs' fault, so stop.
    monkeypatch.setattr(backends, "_WorkerInit", _DieAtStart)
    start = time.perf_counter()
    with pytest.raises(WorkerStartError, match="failed to start .*exit code "
                                               "3"):
        RunSweep(_Sweep({"terrain.seed": [0, 2, 4]}), tmp_path,
                 workers=workers, run_fn=_FakeRun, progress=False)
    assert time.perf_counter() - start < 30
    assert not (tmp_path / "results.jsonl").exists()


def test_an_initializer_that_raises_stops_the_sweep(tmp_path, monkeypatch):
    monkeypatch.setattr(backends, "_WorkerInit", _RaiseAtStart)
    with pytest.raises(WorkerStartError, match="exit code 1"):
        RunSweep(_Sweep({"terrain.seed": [0]}), tmp_path, workers=1,
                 run_fn=_FakeRun, progress=False)
    # pebble logs the initializer's traceback (here, before any redirect).
    assert not (tmp_path / "results.jsonl").exists()


def _DieAtStart(log_path):
    os._exit(3)


def _RaiseAtStart(log_path):
    raise ImportError("no module named 'broken_dependency'")


# ---------------------------------------------------------------------------
# Summary and heat maps.

def test_summary_and_heat_maps(tmp_path):
    sweep = _Sweep({"speed_mps": [0.3, 0.4, 0.5, 0.6],
                    "terrain.seed": [0, 1, 2, SEED_RAISES],
                    "cpg.step_height_m": [0.06, 0.08]})
    results = RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun,
                       progress=False)
    assert len(results) == 32
    summary = (tmp_path / "summary.md").read_text()
    # Completed: 24 (the 8 seed-7 runs failed); successes: speed < 0.45 (12)
    # plus even seeds at 0.5 and 0.6 (8).
    assert "success rate: 83.3% (20/24 completed runs)" in summary
    assert "## `terrain.seed` (rows) × `speed_mps` (columns)" in summary
    assert "| **1** | 100% (2/2) | 100% (2/2) | 0% (0/2) | 0% (0/2) |" in \
        summary
    assert "| **7** | n/a +2 err | n/a +2 err |" in summary
    assert "### `cpg.step_height_m`" in summary
    assert "| 0.5 | 8 | 4 | 67% | 2 |" in summary
    assert "fell: tilted # deg at t = # s" in summary
    stats = json.loads((tmp_path / "summary.json").read_text())
    assert stats["overall"]["successes"] == 20
    assert stats["per_field"]["terrain.seed"]["7"]["errors"] == 8
    names = sorted(p.name for p in tmp_path.glob("heatmap*.png"))
    assert names == ["heatmap.png",
                     "heatmap_speed_mps_vs_cpg_step_height_m.png",
                     "heatmap_terrain_seed_vs_cpg_step_height_m.png"]
    for name in names:
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
        assert (tmp_path / name).stat().st_size > 10_000

    # Random uniform values are binned; summaries also work from the file.
    random_sweep = _Sweep({"speed_mps": {"uniform": [0.2, 0.6]},
                           "terrain.seed": {"integers": [0, 3]}},
                          mode="random", samples=30, seed=1)
    out = tmp_path / "random"
    RunSweep(random_sweep, out, workers=0, run_fn=_FakeRun, progress=False,
             summarize=False)
    stats = SummarizeSweep(ReadResults(out / "results.jsonl"), out)
    assert len(stats["per_field"]["speed_mps"]) == 6       # 6 bins
    assert sum(t["runs"] for t in stats["per_field"]["speed_mps"].values()) \
        == 30
    assert (out / "heatmap.png").exists()


# ---------------------------------------------------------------------------
# Real runs and the command line.

def test_real_runs_on_the_local_pool_through_the_cli(tmp_path, capsys):
    sweep_file = str(ShippedSweepsDir() / "example_flat.yaml")
    assert Cli(["sweep", sweep_file, "--dry-run"]) == 0
    assert "example_flat: 4 runs, all valid; output: " \
           f"{Path('out/sweeps/example_flat')}\n" in capsys.readouterr().out
    # With --overrides, the default output directory is another one.
    outs = set()
    for overrides in ("{duration_s: 0.3}", "{duration_s: 0.4}"):
        assert Cli(["sweep", sweep_file, "--dry-run", "--overrides",
                    overrides]) == 0
        outs.add(capsys.readouterr().out.splitlines()[0].split(
            "output: ")[1])
    assert len(outs) == 2 and all(o.startswith(
        str(Path("out/sweeps/example_flat-"))) for o in outs)
    out = tmp_path / "flat"
    code = Cli(["sweep", sweep_file, "--workers", "2", "--out", str(out),
                "--overrides", "{duration_s: 0.3}", "--no-progress"])
    printed = capsys.readouterr()
    assert code == 0, printed
    assert "4/4 completed runs succeeded" in printed.out
    records = [json.loads(line) for line in _Lines(out / "results.jsonl")]
    assert len(records) == 4
    for r in records:
        assert r["status"] == "ok" and r["success"], r["failure_reason"]
        m = r["metrics"]
        assert m["sim_time_s"] == pytest.approx(0.3, abs=0.011)
        assert not m["fell"] and m["wall_time_s"] > 0
        assert yaml.safe_load(r["scenario_yaml"])["duration_s"] == 0.3
    assert {r["point"]["cpg.gait"] for r in records} == {"trot", "walk"}
    assert (out / "heatmap.png").exists() and (out / "summary.md").exists()
    # Rerunning finds everything done.
    assert Cli(["sweep", sweep_file, "--workers", "2", "--out", str(out),
                "--overrides", "{duration_s: 0.3}", "--no-progress"]) == 0
    assert len(_Lines(out / "results.jsonl")) == 4
    assert f"resuming: 4 of 4 runs already in {out / 'results.jsonl'}" in \
        capsys.readouterr().err
    assert Cli(["sweep", sweep_file, "--out", str(out), "--summary-only",
                "--overrides", "{duration_s: 0.3}"]) == 0
    assert f"wrote {out / 'summary.md'} (4 runs)" in capsys.readouterr().out
    assert Cli(["sweep", sweep_file, "--overrides", "[1]"]) == 2
    assert "--overrides must be a YAML mapping" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# Dask.

def test_dask_local_cluster_runs_records_failures_and_crashes(tmp_path):
    dask = pytest.importorskip("dask")
    distributed = pytest.importorskip("distributed")
    sweep = _Sweep({"terrain.seed": [0, 1, SEED_RAISES, SEED_CRASHES, 2, 4]})
    # One try per task, one task per worker at a time: the crash is the
    # crashing run's alone.
    with dask.config.set({"distributed.scheduler.allowed-failures": 0,
                          "distributed.scheduler.worker-saturation": 1.0}):
        with distributed.LocalCluster(n_workers=1, threads_per_worker=1,
                                      processes=True,
                                      dashboard_address=None) as cluster:
            results = RunSweep(sweep, tmp_path,
                               scheduler=cluster.scheduler_address,
                               run_fn=_FakeRun, progress=False)
    by_seed = {r["point"]["terrain.seed"]: r for r in results}
    assert len(by_seed) == 6
    assert by_seed[SEED_RAISES]["status"] == "failed"
    assert by_seed[SEED_CRASHES]["status"] == "crashed"
    assert "KilledWorker" in by_seed[SEED_CRASHES]["error"]
    for seed in (0, 2, 4):
        assert by_seed[seed]["success"] and by_seed[seed]["backend"] == "dask"
        assert by_seed[seed]["pid"] != os.getpid()
    assert by_seed[1]["status"] == "ok" and not by_seed[1]["success"]
    assert len(_Lines(tmp_path / "results.jsonl")) == 6


def test_dask_bad_scheduler_address_is_a_value_error(tmp_path):
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}), \
            pytest.raises(ValueError, match="cannot connect to the Dask "
                                         "scheduler"):
        RunSweep(_Sweep({"terrain.seed": [0]}), tmp_path,
                 scheduler="tcp://127.0.0.1:9", run_fn=_FakeRun,
                 progress=False)


# ---------------------------------------------------------------------------
# A sweep that dies keeps what finished.

def _InterruptAtSeed5(scenario_yaml, run_dir, name):
    if yaml.safe_load(scenario_yaml)["terrain"]["seed"] == 5:
        raise KeyboardInterrupt  # as ^C in the middle of the sweep
    return _FakeRun(scenario_yaml, run_dir, name)


def test_interrupting_the_local_pool_keeps_finished_runs(tmp_path):
    sweep = _Sweep({"terrain.seed": [0, 2, SEED_HANGS, 4]})
    # ^C while a run hangs (no timeout_s): the sweep stops at once.
    timer = threading.Timer(4.0, os.kill, (os.getpid(), signal.SIGINT))
    start = time.perf_counter()
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            RunSweep(sweep, tmp_path, workers=2, run_fn=_FakeRun,
                     progress=False)
    finally:
        timer.cancel()
    assert time.perf_counter() - start < 20
    seeds = sorted(json.loads(line)["point"]["terrain.seed"]
                   for line in _Lines(tmp_path / "results.jsonl"))
    assert seeds == [0, 2, 4]
    assert "runs recorded: 3 of 4 (1 not run yet)" in \
        (tmp_path / "summary.md").read_text()
    assert not [p for p in multiprocessing.active_children()
                if p.name == "pebble_pool_worker"]


def test_an_interrupted_sweep_keeps_finished_runs_and_resumes(tmp_path):
    _CALLS.clear()
    sweep = _Sweep({"terrain.seed": [0, 2, 5, 4, 6]})
    with pytest.raises(KeyboardInterrupt):
        RunSweep(sweep, tmp_path, workers=0, run_fn=_InterruptAtSeed5,
                 progress=False)
    assert [json.loads(line)["point"]["terrain.seed"]
            for line in _Lines(tmp_path / "results.jsonl")] == [0, 2]
    assert "runs recorded: 2 of 5 (3 not run yet)" in \
        (tmp_path / "summary.md").read_text()
    _CALLS.clear()
    results = RunSweep(sweep, tmp_path, workers=0, run_fn=_FakeRun,
                       progress=False)
    assert [seed for seed, _ in _CALLS] == [5, 4, 6]
    assert [r["point"]["terrain.seed"] for r in results] == [0, 2, 5, 4, 6]


# ---------------------------------------------------------------------------
# The package's layout.

def test_the_sweep_modules_import_downward():
    import ast

    import cpg_drake
    root = Path(cpg_drake.__file__).parent

    def Imports(path):
        names = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                names.add(node.module)
                names.update(f"{node.module}.{a.name}" for a in node.names)
            elif isinstance(node, ast.Import):
                names.update(a.name for a in node.names)
        return names

    # spec <- results <- backends <- runner; report may use spec, results.
    allowed = {"spec": set(), "results": {"spec"},
               "backends": {"spec", "results"}, "report": {"spec", "results"},
               "runner": {"spec", "results", "backends", "report"}}
    prefix = "cpg_drake.studies.sweep."
    for name, ok in allowed.items():
        used = {m[len(prefix):].split(".")[0]
                for m in Imports(root / "studies" / "sweep" / f"{name}.py")
                if m.startswith(prefix)}
        assert used <= ok, (name, used - ok)
    assert (root / "studies" / "sweep" / "__init__.py").read_text().count(
        "\n") == 1                       # a docstring, no re-exports
    for layer in ("simulation", "control", "cpg", "robot", "viz"):
        for path in (root / layer).rglob("*.py"):
            assert not [m for m in Imports(path)
                        if m.startswith("cpg_drake.studies")], path
