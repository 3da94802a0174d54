"""Robustness suites (``cpg_drake.studies.validate``): the suite format, the
disjoint and reproducible splits of the shipped suites, Wilson intervals,
the report, failures and how to rerun them, ``--compare``, and a tiny real
run through the command line.

Most tests inject ``_FakeRun`` (no simulation), which decides from the
scenario YAML.
"""

import json
import math
from pathlib import Path

import pytest
import yaml

from cpg_drake.cli import main as Cli
from cpg_drake.studies import validate
from cpg_drake.studies.validate import (SPLITS, CompareReports,
                                        DefaultValidateDir, FindSuite,
                                        LoadReport, OverlappingOverrides,
                                        ParseSelection,
                                        ParseSuite, ReadOverrides, RunScore,
                                        RunValidate, ShippedSuiteNames,
                                        SignTest, SplitOverlap,
                                        SplitSetSeed, WilsonInterval)

_CALLS = []


def _FakeRun(scenario_yaml, run_dir, name):
    """Fails when the speed is above 0.9 m/s (or, with ``step_height_m``
    above 0.1, never); raises for seed 13."""
    data = yaml.safe_load(scenario_yaml)
    speed, seed = data["speed_mps"], data["terrain"]["seed"]
    _CALLS.append((seed, speed))
    if seed == 13:
        raise RuntimeError("deliberate failure")
    success = speed <= 0.9 or data["cpg"]["step_height_m"] > 0.1
    return {"success": success, "fell": not success,
            "failure_reason": None if success else
            f"fell: tilted {50 + 10 * speed:.1f} deg at t = {speed:.2f} s",
            "progress_ratio": 1.0 if success else 0.5,
            "max_abs_roll_deg": 9.0, "max_abs_pitch_deg": 4.5}


_SUITE = {
    "name": "tiny",
    "description": "a tiny suite",
    "overrides": {"duration_s": 0.3},
    "splits": {"tuning": {"seed": 1,
                          "fields": {"terrain.seed": {"integers": [100, 199]}}},
               "validation": {"seed": 2,
                              "fields": {"terrain.seed":
                                         {"integers": [200, 299]}}}},
    "sets": {
        "speed": {"fields": {"speed_mps": {"uniform": [0.6, 1.0]},
                             "cpg.gait": {"choice": ["trot"]}},
                  "samples": {"tuning": 6, "validation": 20}, "bins": 2},
        "high": {"overrides": {"cpg": {"step_height_m": 0.12}},
                 "fields": {"speed_mps": {"uniform": [0.6, 1.0]}},
                 "samples": {"tuning": 3, "validation": 5}},
    },
}


def _LoadScript(name):
    """Imports scripts/<name>.py as a module."""
    import importlib.util
    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"_script_{name}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _Suite(**changes):
    data = json.loads(json.dumps(_SUITE))
    data.update(changes)
    return ParseSuite(data)


# ---------------------------------------------------------------------------
# Wilson score intervals.

def _ClosedForm(k, n, z=1.959963984540054):
    p = k / n
    center = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n +
                                           z * z / (4 * n * n))
    return center - half, center + half


@pytest.mark.parametrize("k, n", [(0, 10), (10, 10), (5, 10), (47, 50),
                                  (1, 1), (3, 32)])
def test_wilson_intervals_match_the_closed_form(k, n):
    lo, hi = WilsonInterval(k, n)
    expected = _ClosedForm(k, n)
    assert lo == pytest.approx(max(0.0, expected[0]), abs=1e-12)
    assert hi == pytest.approx(min(1.0, expected[1]), abs=1e-12)
    assert 0.0 <= lo <= k / n <= hi <= 1.0


def test_wilson_interval_known_values():
    z2 = 1.959963984540054 ** 2
    assert WilsonInterval(0, 10) == pytest.approx((0.0, z2 / (10 + z2)))
    assert WilsonInterval(10, 10) == pytest.approx((10 / (10 + z2), 1.0))
    assert WilsonInterval(5, 10) == pytest.approx((0.2366, 0.7634), abs=1e-4)
    assert WilsonInterval(47, 50) == pytest.approx((0.8378, 0.9794),
                                                   abs=1e-4)
    assert WilsonInterval(0, 0) is None
    with pytest.raises(ValueError):
        WilsonInterval(11, 10)


def test_sign_test_matches_the_binomial_tails():
    # 10 gained, 1 lost: 2 (C(11,0) + C(11,1)) / 2^11 = 24 / 2048.
    assert SignTest(10, 1) == pytest.approx(24 / 2048)
    assert SignTest(1, 10) == SignTest(10, 1)
    # An even split, or no flip at all, says nothing.
    assert SignTest(3, 3) == 1.0 and SignTest(0, 0) == 1.0
    assert SignTest(4, 0) == pytest.approx(2 / 16)
    # Against a direct sum over the whole distribution.
    n, g = 13, 3
    pmf = [math.comb(n, k) / 2 ** n for k in range(n + 1)]
    assert SignTest(g, n - g) == pytest.approx(
        sum(q for q in pmf if q <= pmf[g] + 1e-15))
    with pytest.raises(ValueError, match="gained and lost"):
        SignTest(-1, 2)


def test_run_score_is_success_plus_margins():
    record = {"status": "ok", "success": True,
              "metrics": {"progress_ratio": 1.3, "max_abs_roll_deg": 9.0,
                          "max_abs_pitch_deg": -4.5},
              "scenario_yaml": "fall: {max_tilt_deg: 45.0}\n"}
    # (1 * 1 + 0.5 * 1 + 0.5 * (1 - 9/45)) / 2
    assert RunScore(record) == pytest.approx((1 + 0.5 + 0.5 * 0.8) / 2)
    failed = dict(record, success=False)
    failed["metrics"] = {"progress_ratio": 0.5, "max_abs_roll_deg": 60.0,
                         "max_abs_pitch_deg": 1.0}
    assert RunScore(failed) == pytest.approx(0.5 * 0.5 / 2)
    assert RunScore({"status": "crashed"}) == 0.0
    assert RunScore(record, {"success": 1, "progress": 0, "tilt": 0}) == 1.0


# ---------------------------------------------------------------------------
# The suite format and the splits.

def test_shipped_suites_parse_with_the_sizes_asked_for():
    assert ShippedSuiteNames() == ["flat", "push", "rock_bars", "slope",
                                   "transitions"]
    bars = FindSuite("rock_bars")
    assert bars.Set("bars_2_6").samples["validation"] >= 50
    push = FindSuite("push")
    assert push.Set("sides").samples["validation"] >= 32
    assert set(push.sets) >= {"sides", "directions", "force_3000", "speed"}
    assert set(FindSuite("slope").sets) >= {"angle", "friction"}
    assert set(FindSuite("flat").sets) == {"trot", "walk", "pace", "jump",
                                          "bound", "pronk"}
    for name in ShippedSuiteNames():
        suite = FindSuite(name)
        for s in suite.sets.values():
            assert 1 <= s.samples["tuning"] <= 16, (name, s.name)


@pytest.mark.parametrize("name", ["flat", "push", "rock_bars", "slope",
                                  "transitions"])
def test_shipped_splits_are_disjoint_and_reproducible(name):
    suite = FindSuite(name)
    for set_name in suite.sets:
        overlap = SplitOverlap(suite, set_name)
        assert overlap["scenarios"] == [], (name, set_name)
        assert all(v == [] for v in overlap["values"].values()), overlap
        runs = {}
        for split in SPLITS:
            a = runs[split] = suite.SetSweep(set_name, split).Runs()
            # Drawn again from a fresh load: the same points (a run's
            # scenario and id follow from its point; resolving them all
            # again would double the test's time).
            b = FindSuite(name).SetSweep(set_name, split).Points()
            assert [r.point for r in a] == list(b)
            assert len({r.scenario_sha256 for r in a}) == len(a)
            # --limit keeps the first runs.
            assert [r.run_id for r in suite.SetSweep(
                set_name, split, limit=2).Runs()] == [r.run_id
                                                      for r in a[:2]]
        if name == "rock_bars":
            seeds = {split: {r.point["terrain.seed"] for r in runs[split]}
                     for split in SPLITS}
            assert max(seeds["tuning"]) < min(seeds["validation"])
            assert min(seeds["tuning"]) >= 10   # not the fixed seeds 0-9


def test_the_transitions_suite_runs_what_the_matrix_script_runs():
    """Each run of the transitions suite is the matrix's run of its pair and
    switch time (scripts/gait_transitions.py: next.yaml's controller, 8 s
    at 0.5 m/s), every field equal, and it changes the gait."""
    from cpg_drake.simulation.scenarios import DumpScenario, LoadScenario
    script = _LoadScript("gait_transitions")
    suite = FindSuite("transitions")
    for set_name in suite.sets:
        for run in suite.SetSweep(set_name, "tuning", limit=3).Runs():
            got = LoadScenario(scenario_text=run.scenario_yaml)
            (command,) = got.commands
            assert command.gait != got.cpg.gait
            assert set_name == f"from_{got.cpg.gait}"
            assert 4.0 <= command.time_s <= 4.5
            want = LoadScenario(scenario_text=script.Text(
                got.cpg.gait, command.gait, 0.5, command.time_s, 8.0,
                "next"))
            got.description = want.description
            assert DumpScenario(got) == DumpScenario(want)


def test_suite_presets_merge_under_its_overrides():
    suite = _Suite(presets=["next"])
    assert suite.overrides["reflexes"]["yaw_stroke"]["gain"] == 0.5
    assert suite.overrides["duration_s"] == 0.3      # the suite's own
    with pytest.raises(ValueError, match="unknown preset 'nope'"):
        _Suite(presets=["nope"])
    with pytest.raises(ValueError, match="presets must be a list"):
        _Suite(presets="next")


def test_shipped_sets_stay_in_range():
    from cpg_drake.robot.klibrary import GAIT_MOTIONS
    for split in SPLITS:
        for s in ("trot", "walk"):
            for run in FindSuite("flat").SetSweep(s, split).Runs():
                data = yaml.safe_load(run.scenario_yaml)
                assert data["cpg"]["gait"] == s
                assert 0 < data["speed_mps"] <= GAIT_MOTIONS[s].max_speed
        for run in FindSuite("push").SetSweep("sides", split).Runs():
            push = yaml.safe_load(run.scenario_yaml)["pushes"][0]
            assert push["direction_deg"] in (-90.0, 90.0)
            assert 0 <= push["gait_phase"] < 1 and push["force_N"] == 2000
        for run in FindSuite("push").SetSweep("force_3000", split).Runs():
            assert yaml.safe_load(run.scenario_yaml)["pushes"][0][
                "force_N"] == 3000
        for run in FindSuite("rock_bars").SetSweep("bars_8cm", split).Runs():
            data = yaml.safe_load(run.scenario_yaml)
            assert data["terrain"]["bar_height_max_m"] == 0.08
            assert data["cpg"]["step_height_m"] == 0.12


def test_slope_runs_cover_the_whole_terrain():
    """Each slope run lasts long enough that meeting the progress criterion
    takes the body 1 m past the end of the descent."""
    from cpg_drake.robot.terrain import _SlopeBreaks
    from cpg_drake.simulation.metrics import CommandedDistance
    from cpg_drake.simulation.scenarios import LoadScenario
    suite = FindSuite("slope")
    for set_name in suite.sets:
        for split in SPLITS:
            for run in suite.SetSweep(set_name, split).Runs():
                scenario = LoadScenario(scenario_text=run.scenario_yaml)
                end = _SlopeBreaks(scenario.terrain)[3]
                need = end + 1.0 - scenario.initial.x_m
                walked = scenario.criteria.min_progress_ratio * \
                    CommandedDistance(scenario, scenario.duration_s)
                assert scenario.criteria.min_progress_ratio >= 0.8
                assert walked >= need, (set_name, split, run.point)


def test_splits_are_drawn_from_disjoint_seeds():
    suite = _Suite()
    tuning = suite.SetSweep("speed", "tuning").Runs()
    validation = suite.SetSweep("speed", "validation").Runs()
    assert {r.point["terrain.seed"] for r in tuning} <= set(range(100, 200))
    assert {r.point["terrain.seed"] for r in validation} <= \
        set(range(200, 300))
    assert suite.SetSweep("speed", "tuning").seed == SplitSetSeed(1, "speed")
    assert SplitSetSeed(1, "speed") != SplitSetSeed(2, "speed")
    assert SplitSetSeed(1, "speed") != SplitSetSeed(1, "high")
    # The split fields come first, then the set's.
    assert list(tuning[0].point) == ["terrain.seed", "speed_mps", "cpg.gait"]


@pytest.mark.parametrize("change, message", [
    ({"splits": {"tuning": {"seed": 1}}}, "exactly"),
    ({"splits": {"tuning": {"seed": 1}, "validation": {"seed": 1}}},
     "different seeds"),
    ({"splits": {"tuning": {"seed": 1, "fields": {
        "terrain.seed": {"integers": [0, 10]}}},
        "validation": {"seed": 2, "fields": {
            "terrain.seed": {"integers": [10, 20]}}}}}, "disjoint"),
    ({"splits": {"tuning": {"seed": 1, "fields": {
        "terrain.seed": {"integers": [0, 10]}}},
        "validation": {"seed": 2}}}, "same split fields"),
    ({"sets": {"x": {"fields": {"terrain.seed": [1]},
                     "samples": {"tuning": 1, "validation": 1}}}},
     "drawn by the splits"),
    ({"sets": {"x": {"fields": {"speed_mps": [1.0]}}}}, "samples"),
    ({"sets": {"x": {"fields": {"speed_mps": [1.0]},
                     "samples": {"tuning": 1}}}}, "both splits"),
    ({"sets": {"x": {"fields": {"speed_mps": [1.0]}, "axes": ["cpg.gait"],
                     "samples": {"tuning": 1, "validation": 1}}}},
     "axes must list"),
    ({"sets": {"x": {"fieldz": {}}}}, "unknown key"),
    ({"splitz": {}}, "unknown suite key"),
])
def test_bad_suites_are_rejected_with_the_problem_named(change, message):
    with pytest.raises(ValueError, match=message):
        _Suite(**change)


def test_selection_and_overrides(tmp_path):
    chosen = ParseSelection(["push:sides,speed", "rock_bars", "push:sides"])
    assert [(s.name, sets) for s, sets in chosen] == [
        ("push", ["sides", "speed"]),
        ("rock_bars", ["bars_2_6", "bars_8cm", "flight_gaits"])]
    assert [s.name for s, _ in ParseSelection()] == ShippedSuiteNames()
    with pytest.raises(ValueError, match="has no set 'nope'; its sets are"):
        ParseSelection(["push:nope"])
    with pytest.raises(ValueError, match="not a shipped suite"):
        ParseSelection(["nope"])
    path = tmp_path / "best.yaml"
    path.write_text("# tuned\nreflexes: {rpy: {k_rpy: 2.0}}\n")
    assert ReadOverrides(str(path)) == {"reflexes": {"rpy": {"k_rpy": 2.0}}}
    assert ReadOverrides("{duration_s: 0.5}") == {"duration_s": 0.5}
    assert ReadOverrides(None) is None and ReadOverrides("{}") is None
    with pytest.raises(ValueError, match="mapping"):
        ReadOverrides("[1]")
    sides = FindSuite("push").SetSweep("sides")
    assert OverlappingOverrides({"pushes": [{"time_s": 0.1}]}, sides) == []
    assert OverlappingOverrides({"pushes": [{}], "speed_mps": 0.5},
                                FindSuite("push").SetSweep("speed")) == [
        "speed_mps"]
    a = DefaultValidateDir("validation", None)
    assert a == Path("out/validate")
    assert DefaultValidateDir("tuning", None) == Path("out/validate-tuning")
    b = DefaultValidateDir("validation", {"duration_s": 0.5})
    assert b.name.startswith("validate-") and b != a
    assert b == DefaultValidateDir("validation", ReadOverrides(
        "duration_s: 0.5"))


# ---------------------------------------------------------------------------
# The report.

def test_validate_writes_the_report(tmp_path):
    _CALLS.clear()
    out = tmp_path / "v"
    report = RunValidate([(_Suite(), ["speed", "high"])], out, workers=0,
                         run_fn=_FakeRun, progress=False)
    assert len(_CALLS) == 25
    s = report["suites"]["tiny"]["sets"]["speed"]
    speeds = [r["point"]["speed_mps"] for r in s["outcomes"]]
    successes = sum(v <= 0.9 for v in speeds)
    assert s["runs"] == s["completed"] == 20 and s["successes"] == successes
    assert s["wilson95"] == pytest.approx(list(WilsonInterval(successes,
                                                              20)))
    high = report["suites"]["tiny"]["sets"]["high"]
    assert high["successes"] == high["completed"] == 5
    assert report["suites"]["tiny"]["total"]["successes"] == successes + 5
    # Factors: the uniform field in its 2 bins, the choice by value; the
    # layout seed is not a factor.
    assert list(s["factors"]) == ["speed_mps", "cpg.gait"]
    assert list(s["factors"]["speed_mps"]) == ["[0.6, 0.8)", "[0.8, 1]"]
    low = s["factors"]["speed_mps"]["[0.6, 0.8)"]
    assert low["successes"] == low["completed"] == sum(v < 0.8
                                                       for v in speeds)
    assert s["factors"]["cpg.gait"]["trot"]["runs"] == 20
    # Failure reasons, grouped with the numbers masked.
    assert list(s["failure_reasons"]) == ["fell: tilted # deg at t = # s"]
    assert s["failure_reasons"]["fell: tilted # deg at t = # s"]["runs"] == \
        20 - successes
    # One scenario file per failure that reruns it.
    assert len(s["failures"]) == 20 - successes > 0
    for failure in s["failures"]:
        path = Path(failure["scenario_file"])
        assert path.parent == out / "failures" / "tiny" / "speed"
        text = path.read_text()
        assert text.startswith("# tiny:speed (validation split), sample")
        data = yaml.safe_load(text)
        assert data["speed_mps"] == failure["point"]["speed_mps"] > 0.9
        assert data["terrain"]["seed"] == failure["point"]["terrain.seed"]
        assert failure["command"] == (
            f"cpg-drake run --scenario-text \"$(cat {path})\" --out "
            f"out/repro/tiny-speed-{path.stem}")
    md = (out / "report.md").read_text()
    assert "# Robustness report: validation split" in md
    lo, hi = WilsonInterval(successes, 20)
    assert (f"| tiny | speed | 20 | {successes}/20 | "
            f"{100 * successes / 20:.1f}% | {100 * lo:.1f}–{100 * hi:.1f}% "
            f"| 0 |") in md
    assert "| fell: tilted # deg at t = # s |" in md
    assert "cpg-drake run --scenario-text" in md
    assert "![speed_mps x cpg.gait](figures/tiny__speed__speed_mps_vs_cpg_" \
           "gait.png)" in md
    assert "![speed_mps](figures/tiny__high__speed_mps.png)" in md
    for name in ("success_rates.png", "tiny__speed__speed_mps_vs_cpg_gait"
                 ".png", "tiny__high__speed_mps.png"):
        assert (out / "figures" / name).read_bytes()[:4] == b"\x89PNG"
    saved = LoadReport(out)
    assert saved["suites"]["tiny"]["sets"]["speed"]["successes"] == successes
    assert "scenario_yaml" not in saved["suites"]["tiny"]["sets"]["speed"][
        "failures"][0]
    # Rerunning runs nothing and writes the same numbers.
    _CALLS.clear()
    again = RunValidate([(_Suite(), ["speed", "high"])], out, workers=0,
                        run_fn=_FakeRun, progress=False)
    assert _CALLS == []
    assert again["total"] == report["total"]


def test_limit_and_the_tuning_split(tmp_path):
    _CALLS.clear()
    report = RunValidate([(_Suite(), ["speed"])], tmp_path, split="tuning",
                         limit=4, workers=0, run_fn=_FakeRun, progress=False)
    s = report["suites"]["tiny"]["sets"]["speed"]
    assert s["runs"] == s["planned"] == 4 and s["samples_in_split"] == 6
    assert all(100 <= seed < 200 for seed, _ in _CALLS)
    assert "at most 4 (--limit)" in (tmp_path / "report.md").read_text()


def test_errors_are_counted_apart(tmp_path):
    suite = _Suite(splits={"tuning": {"seed": 1, "fields": {
        "terrain.seed": {"integers": [10, 12]}}}, "validation": {
        "seed": 2, "fields": {"terrain.seed": {"integers": [13, 13]}}}})
    report = RunValidate([(suite, ["high"])], tmp_path, workers=0,
                         run_fn=_FakeRun, progress=False)
    s = report["suites"]["tiny"]["sets"]["high"]
    assert s["errors"] == s["runs"] == 5 and s["completed"] == 0
    assert s["wilson95"] is None and s["score"] == 0.0
    assert "failed: RuntimeError: deliberate failure" in s["failure_reasons"]
    assert len(list((tmp_path / "failures").rglob("*.yaml"))) == 5


def test_compare_lists_the_flipped_runs(tmp_path):
    base = tmp_path / "base"
    RunValidate([(_Suite(), ["speed", "high"])], base, workers=0,
                run_fn=_FakeRun, progress=False)
    # Higher steps make every run of "speed" succeed; nothing else changes.
    tuned = tmp_path / "tuned"
    report = RunValidate([(_Suite(), ["speed", "high"])], tuned, workers=0,
                         run_fn=_FakeRun, progress=False,
                         overrides={"cpg": {"step_height_m": 0.11}},
                         compare_dir=base)
    compare = report["compare"]
    base_report = LoadReport(base)
    failed_before = base_report["suites"]["tiny"]["sets"]["speed"][
        "completed"] - base_report["suites"]["tiny"]["sets"]["speed"][
        "successes"]
    c = compare["sets"]["tiny:speed"]
    assert c["matched"] == 20 and c["unmatched"] == 0
    assert c["failure_to_success"] == failed_before > 0
    assert c["success_to_failure"] == 0
    assert len(c["flipped"]) == failed_before
    flip = c["flipped"][0]
    assert flip["run_id"] != flip["baseline_run_id"]   # other overrides
    assert flip["baseline_reason"].startswith("fell: tilted")
    assert compare["sets"]["tiny:high"]["both_succeeded"] == 5
    assert compare["total"]["failure_to_success"] == failed_before
    md = (tuned / "report.md").read_text()
    assert f"## Compared with `{base}`" in md
    assert f"| tiny:speed | 20 | {20 - failed_before} | 0 | 0 | " \
           f"{failed_before} | 0 |" in md
    assert "failure → success (fell: tilted" in md
    assert (f"p = {SignTest(failed_before, 0):.3g} for {failed_before} "
            f"gained against 0 lost") in md
    # And back: the baseline against the tuned run.
    back = CompareReports(base_report, LoadReport(tuned))
    assert back["sets"]["tiny:speed"]["success_to_failure"] == failed_before
    # Another split is not comparable.
    other = dict(base_report, split="tuning")
    with pytest.raises(ValueError, match="cannot compare"):
        CompareReports(LoadReport(tuned), other)


def test_an_interrupted_validate_keeps_a_report(tmp_path):
    calls = []

    def Interrupt(scenario_yaml, run_dir, name):
        calls.append(name)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return _FakeRun(scenario_yaml, run_dir, name)
    validate_suite = _Suite()
    with pytest.raises(KeyboardInterrupt):
        RunValidate([(validate_suite, ["speed", "high"])], tmp_path,
                    workers=0, run_fn=Interrupt, progress=False)
    saved = LoadReport(tmp_path)
    assert saved["suites"]["tiny"]["sets"]["speed"]["runs"] == 3
    assert saved["suites"]["tiny"]["sets"]["high"]["runs"] == 0


# ---------------------------------------------------------------------------
# Real runs through the command line.

def test_validate_cli_real_runs(tmp_path, capsys):
    assert Cli(["validate", "--dry-run", "--limit", "2"]) == 0
    out = capsys.readouterr().out
    assert "rock_bars:bars_2_6: 2 runs (validation split" in out
    assert "output: out/validate" in out
    suite_file = tmp_path / "tiny.yaml"
    data = json.loads(json.dumps(_SUITE))
    data["sets"] = {"high": data["sets"]["high"]}
    suite_file.write_text(yaml.safe_dump(data))
    out_dir = tmp_path / "real"
    code = Cli(["validate", str(suite_file), "--limit", "2", "--workers",
                "2", "--out", str(out_dir), "--no-progress", "--overrides",
                "{duration_s: 0.3}"])
    printed = capsys.readouterr()
    assert code == 0, printed
    assert "tiny:high: 100.0% (2/2) [34.2, 100.0], 0 errors" in printed.out
    report = LoadReport(out_dir)
    runs = report["suites"]["tiny"]["sets"]["high"]["outcomes"]
    assert [r["status"] for r in runs] == ["ok", "ok"]
    records = [json.loads(line) for line in (
        out_dir / "runs" / "tiny" / "high" / "results.jsonl").read_text(
    ).splitlines()]
    assert all(r["metrics"]["sim_time_s"] == pytest.approx(0.3, abs=0.011)
               for r in records)
    # Compare against itself: nothing flips.
    assert Cli(["validate", str(suite_file), "--limit", "2", "--out",
                str(out_dir), "--no-progress", "--overrides",
                "{duration_s: 0.3}", "--compare", str(out_dir)]) == 0
    assert "2 matched runs, 0 success -> failure, 0 failure -> success" in \
        capsys.readouterr().out
    assert Cli(["validate", "nope"]) == 2
    assert "not a shipped suite" in capsys.readouterr().err
    assert Cli(["validate", "--compare", str(tmp_path)]) == 2
    assert "no report.json" in capsys.readouterr().err


def test_validate_module_imports_downward():
    import ast
    import cpg_drake
    root = Path(cpg_drake.__file__).parent
    for name in ("validate.py", "tune.py"):
        tree = ast.parse((root / "studies" / name).read_text())
        modules = {n.module for n in ast.walk(tree)
                   if isinstance(n, ast.ImportFrom) and n.module}
        assert not {m for m in modules if m.startswith("cpg_drake.cli")}
    for layer in ("simulation", "control", "cpg", "robot", "viz"):
        for path in (root / layer).rglob("*.py"):
            assert "cpg_drake.studies" not in path.read_text(), path
    assert validate.__doc__ and "Suite file format" in validate.__doc__


def test_the_dry_run_describes_each_split_with_its_own_seed_range():
    from cpg_drake.studies.validate import FindSuite
    suite = FindSuite("rock_bars")
    tuning = suite.Describe("bars_2_6", "tuning")
    validation = suite.Describe("bars_2_6", "validation")
    assert any("[10000, 19999]" in line for line in tuning)
    assert any("[20000, 29999]" in line for line in validation)
