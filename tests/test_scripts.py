"""The example scripts in scripts/ run in their quick modes (so they are kept
working as the library changes). Each is imported from its file and its
``main(argv)`` called in-process."""

import importlib.util
import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


def _Load(name):
    """Imports scripts/<name>.py as a module."""
    path = SCRIPTS / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"_script_{name}", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("name", ["build_diagram", "run_scenario",
                                  "train_gait", "profile_controller",
                                  "bench_in_plant", "hopf_coupling",
                                  "gait_cot", "gait_transitions",
                                  "calibrate_speeds", "learn_body_plan"])
def test_script_has_usage_docstring_and_help(name, capsys):
    module = _Load(name)
    assert module.__doc__ and f"scripts/{name}.py" in module.__doc__
    with pytest.raises(SystemExit) as e:
        module.main(["--help"])
    assert e.value.code == 0
    assert "usage" in capsys.readouterr().out.lower()


def test_build_diagram_lists_systems_ports_and_writes_dot(tmp_path, capsys):
    module = _Load("build_diagram")
    dot = tmp_path / "quadruped.dot"
    assert module.main(["--scenario", "flat_trot", "--no-loggers",
                        "--dot", str(dot)]) == 0
    out = capsys.readouterr().out
    for system in ("plant (MultibodyPlant)", "cpg_knee (CpgUnit)",
                   "state_analysis (StateAnalysisObserver)",
                   "reflex_sum (ReflexSum)"):
        assert system in out
    assert "in  reflex [4] <- reflex_per_joint_type.y2" in out
    assert "out neurons [8]" in out
    assert "VectorLogSink" not in out
    text = dot.read_text()
    assert text.lstrip().startswith("digraph") and "cpg_knee" in text


@pytest.mark.skipif(shutil.which("dot") is None,
                    reason="Graphviz's dot is not installed")
def test_build_diagram_png(tmp_path):
    module = _Load("build_diagram")
    png = tmp_path / "quadruped.png"
    assert module.main(["--scenario", "rock_bars", "--png", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_build_diagram_png_without_graphviz_says_how_to_get_it(
        tmp_path, capsys, monkeypatch):
    # Graphviz is optional: without its dot program, a clear message and
    # status 1 (PATH emptied, so dot cannot be found even where it exists).
    monkeypatch.setenv("PATH", str(tmp_path))
    module = _Load("build_diagram")
    png = tmp_path / "quadruped.png"
    assert module.main(["--scenario", "rock_bars", "--png", str(png)]) == 1
    assert "apt-get install graphviz" in capsys.readouterr().err
    assert not png.exists()


def test_build_diagram_rejects_unknown_scenario(capsys):
    module = _Load("build_diagram")
    assert module.main(["--scenario", "no_such_scenario"]) == 2
    assert "no_such_scenario" in capsys.readouterr().err


def test_run_scenario_short_run_with_overrides(tmp_path, capsys):
    module = _Load("run_scenario")
    metrics_file = tmp_path / "metrics.json"
    status = module.main([
        "--scenario", "flat_walk", "--duration", "0.5", "--no-criteria",
        "--scenario-text", "{speed_mps: 0.3}",
        "--set", "reflexes.collision.enabled=false",
        "--set", "heading.enabled=false",
        "--json", str(metrics_file)])
    out = capsys.readouterr().out
    assert status == 0, out
    assert "success" in out and "max_abs_roll_deg" in out
    metrics = json.loads(metrics_file.read_text())
    assert metrics["success"] and metrics["sim_time_s"] == pytest.approx(0.5)
    assert metrics["gait"] == "walk"
    assert metrics["commanded_speed_mps"] == pytest.approx(0.3)


def test_run_scenario_make_scenario_applies_overrides_in_order():
    module = _Load("run_scenario")
    s = module.MakeScenario(
        "push_2000N", "{speed_mps: 0.5}",
        ["pushes[0].force_N=1500", "reflexes.rpy.enabled=false",
         "speed_mps=0.8"], duration=5.0, no_criteria=True)
    assert s.speed_mps == pytest.approx(0.8)
    assert s.pushes[0].force_N == pytest.approx(1500.0)
    assert not s.reflexes.rpy.enabled and s.reflexes.collision.enabled
    assert s.duration_s == pytest.approx(5.0)
    assert s.criteria.min_progress_ratio == 0.0


@pytest.mark.parametrize("argv, message", [
    (["--set", "no_such_field=1"], "no_such_field"),
    (["--set", "speed_mps"], "FIELD=VALUE"),
    (["--scenario", "no_such_scenario"], "no_such_scenario"),
    (["--set", "speed_mps=99"], "speed_mps"),
])
def test_run_scenario_bad_input_is_one_error_line(argv, message, capsys):
    module = _Load("run_scenario")
    assert module.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_train_gait_quick_prints_cycle_and_floquet(tmp_path, capsys):
    module = _Load("train_gait")
    out_file = tmp_path / "pronk.json"
    assert module.main(["--gait", "pronk", "--quick", "--iterations", "60",
                        "--out", str(out_file)]) == 0
    out = capsys.readouterr().out
    assert "limit cycle: period" in out
    assert "Floquet multipliers" in out and "Eq. 5 regulation" in out
    saved = json.loads(out_file.read_text())
    assert saved["gait"] == "pronk" and len(saved["W"]) == 8
    assert saved["training"]["iterations"] == 60
    assert len(saved["floquet_multipliers_abs"]) == 8


def test_profile_controller_times_every_python_callback(capsys):
    module = _Load("profile_controller")
    assert module.main(["--scenario", "flat_trot", "--duration", "0.1"]) == 0
    out = capsys.readouterr().out
    assert "all timed Python callbacks" in out
    for key in ("CpgUnit._CalcDesiredState", "CpgUnit.DoCalcTimeDerivatives",
                "StateAnalysisObserver._Update", "FallDetector._Check"):
        assert key in out
    # The wrappers are removed afterwards.
    from cpg_drake.cpg.unit import CpgUnit
    assert CpgUnit.DoCalcTimeDerivatives.__code__.co_name == \
        "DoCalcTimeDerivatives"


def test_bench_in_plant_prints_every_unit_kind(capsys):
    module = _Load("bench_in_plant")
    assert module.main(["--duration", "0.05", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "floor (plant replaying)" in out
    for kind in ("trivial", "cpg_unit"):
        line = next(row for row in out.splitlines()
                    if row.strip().startswith(kind))
        in_loop, alone, ratio = (float(v) for v in line.split()[1:])
        assert alone > 0 and ratio == pytest.approx(in_loop / alone,
                                                    rel=0.01, abs=0.01)


def test_gait_cot_quick_writes_rows_and_plot(tmp_path, capsys):
    module = _Load("gait_cot")
    assert module.main(["--quick", "--gaits", "bound", "--out",
                        str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "gait_cot.json").read_text())
    assert len(rows) == 1 and rows[0]["gait"] == "bound"
    assert rows[0]["sim_time_s"] == pytest.approx(1.0)
    assert rows[0]["peak_foot_force_N"] > 0
    assert (tmp_path / "gait_cot.png").stat().st_size > 10_000


def test_gait_transitions_quick_judges_one_pair(tmp_path, capsys):
    module = _Load("gait_transitions")
    assert module.main(["--quick", "--gaits", "trot", "walk", "--out",
                        str(tmp_path)]) == 0
    rows = json.loads((tmp_path / "transitions.json").read_text())
    assert [(r["from"], r["to"]) for r in rows] == [("trot", "walk")]
    assert {"fell", "continuous", "transition_time_s",
            "success"} <= set(rows[0])
    assert (tmp_path / "transitions.png").stat().st_size > 5_000


def test_gait_transitions_counts_several_switch_times_per_pair(tmp_path):
    module = _Load("gait_transitions")
    rows = [{"from": "trot", "to": "walk", "success": ok, "fell": fell,
             "transition_time_s": tt}
            for ok, fell, tt in ((True, False, 0.5), (True, False, 1.5),
                                 (False, True, None))]
    rows.append({"from": "walk", "to": "trot", "success": True,
                 "fell": False, "transition_time_s": 0.0})
    cells = module.Cells(rows)
    assert [len(cells[p]) for p in (("trot", "walk"), ("walk", "trot"))] \
        == [3, 1]
    module.Plot(rows, ["walk", "trot"], tmp_path / "m.png", "two switches")
    assert (tmp_path / "m.png").stat().st_size > 5_000
    with pytest.raises(SystemExit):
        module.main(["--switches", "4", "4", "--out", str(tmp_path)])


def test_gait_transitions_compares_runs_with_a_baseline(tmp_path):
    module = _Load("gait_transitions")

    def Row(a, b, t, ok):
        return {"from": a, "to": b, "switch_s": t, "success": ok,
                "failure_reason": None if ok else f"{a} {b} {t} failed"}
    baseline = [Row("trot", "walk", 4.0, True), Row("trot", "walk", 4.08,
                                                    False),
                Row("walk", "trot", 4.0, True)]
    rows = [Row("trot", "walk", 4.0, False), Row("trot", "walk", 4.08, True),
            Row("walk", "trot", 4.0, True), Row("walk", "trot", 4.08, True)]
    c = module.ComparePairs(rows, baseline)
    assert (c["matched"], c["unchanged"], c["unmatched"]) == (3, 1, 1)
    assert [(f["to"], f["switch_s"]) for f in c["gained"]] == [("walk", 4.08)]
    assert c["gained"][0]["reason"] == "trot walk 4.08 failed"  # baseline's
    assert [f["reason"] for f in c["lost"]] == ["trot walk 4.0 failed"]
    assert c["sign_test_p"] == 1.0
    with pytest.raises(SystemExit):
        module.main(["--quick", "--compare", str(tmp_path / "none"),
                     "--out", str(tmp_path / "out")])


def test_calibrate_speeds_quick_measures_and_writes_a_calibration(tmp_path):
    from cpg_drake.robot.speed_calibration import LoadSpeedCalibrations
    module = _Load("calibrate_speeds")
    target = tmp_path / "calibration.json"
    assert module.main(["--quick", "--gaits", "trot", "--out",
                        str(tmp_path / "runs"), "--write", str(target)]) == 0
    points = json.loads((tmp_path / "runs" / "calibration.json").read_text())
    assert [p["gait"] for p in points] == ["trot", "trot"]
    trot = LoadSpeedCalibrations(target)["trot"]
    assert all(v > 0 for v in trot.speed_mps)
    # The stride for the first point's body speed is its stride.
    assert trot.Stride(trot.speed_mps[0]) == pytest.approx(trot.stride_mps[0])


def test_gait_transitions_on_two_workers_judges_as_in_process(tmp_path):
    module = _Load("gait_transitions")
    argv = ["--gaits", "trot", "walk", "--pairs", "trot:walk", "--switches",
            "0.5", "0.6", "--duration", "1.2"]
    assert module.main(argv + ["--out", str(tmp_path / "one")]) == 0
    assert module.main(argv + ["--out", str(tmp_path / "pool"),
                               "--workers", "2"]) == 0
    for t in ("0.5", "0.6"):
        rows = [json.loads((tmp_path / d / f"trot_to_walk_at_{t}" /
                            "pair.json").read_text()) for d in ("one", "pool")]
        assert rows[0] == rows[1] and rows[0]["switch_s"] == float(t)
    assert (tmp_path / "pool" / "workers.log").exists()


def test_calibrate_speeds_overrides_keep_the_measurement_fields():
    module = _Load("calibrate_speeds")
    data = yaml.safe_load(module.Text(
        "bound", 0.3, 5.0, "next", {
            "speed_mps": 9.0, "reflexes": {"posture": {"attitude_gain": 2.0}},
            "speed_control": {"enabled": True},
            "cpg": {"speed_calibration": True, "step_height_m": 0.1}}))
    assert data["reflexes"]["posture"]["attitude_gain"] == 2.0
    assert data["cpg"]["step_height_m"] == 0.1
    assert data["speed_mps"] == 0.3 and data["duration_s"] == 5.0
    assert data["speed_control"]["enabled"] is False
    assert data["cpg"]["speed_calibration"] is False
    assert data["cpg"]["gait"] == "bound"
    # next.yaml's settings stay under the overrides.
    assert data["reflexes"]["yaw_stroke"]["gain"] == 0.5


def _ScratchBoundLibrary(module, monkeypatch, tmp_path):
    """Points the script and the k-library loader at a copy of the bound's
    library in tmp_path (the shipped file is never written)."""
    import cpg_drake.robot.klibrary as klibrary
    shipped = klibrary.LibraryPath
    scratch = tmp_path / "bound.npz"
    shutil.copyfile(shipped("bound"), scratch)

    def Path_(gait):
        return scratch if gait == "bound" else shipped(gait)
    monkeypatch.setattr(klibrary, "LibraryPath", Path_)
    monkeypatch.setattr(module, "LibraryPath", Path_)
    return scratch


def test_learn_body_plan_iterates_and_writes_the_plan(tmp_path, monkeypatch,
                                                      capsys):
    from cpg_drake.robot.body_plan import LoadBodyPlan
    from cpg_drake.robot.klibrary import BuildKLibrary, KLibrary
    module = _Load("learn_body_plan")
    scratch = _ScratchBoundLibrary(module, monkeypatch, tmp_path)
    before = scratch.read_bytes()
    plan_path = tmp_path / "bound_body_plan.json"
    monkeypatch.setattr(module, "BodyPlanPath", lambda gait: plan_path)
    argv = ["--gait", "bound", "--iterations", "1", "--duration", "1.0",
            "--window", "0.3", "1.0", "--out", str(tmp_path / "runs")]
    # --no-write: two runs, their residuals, and the library put back.
    assert module.main(argv + ["--no-write"]) == 0
    history = json.loads((tmp_path / "runs" / "learning.json").read_text())
    assert [r["iteration"] for r in history["iterations"]] == [0, 1]
    assert all(r["residual"]["pitch_deg"] >= 0 for r in history["iterations"])
    assert scratch.read_bytes() == before and not plan_path.exists()
    # Written: the plan, and the library built on it.
    assert module.main(argv) == 0
    plan = LoadBodyPlan(plan_path)
    assert json.loads(plan_path.read_text())["learned"]["iterations"] == 1
    built = BuildKLibrary("bound", body_plan=plan)
    np.testing.assert_allclose(KLibrary.Load(scratch).a, built.a)
    assert "wrote" in capsys.readouterr().out


def test_learn_body_plan_puts_the_library_back_when_it_fails(
        tmp_path, monkeypatch, capsys):
    module = _Load("learn_body_plan")
    scratch = _ScratchBoundLibrary(module, monkeypatch, tmp_path)
    before = scratch.read_bytes()

    def Broken(*args, **kwargs):
        raise ValueError("no phase")
    monkeypatch.setattr(module, "RealizedBodyPlan", Broken)
    with pytest.raises(SystemExit) as e:
        module.main(["--gait", "bound", "--iterations", "1", "--duration",
                     "1.0", "--window", "0.3", "1.0", "--out",
                     str(tmp_path / "runs")])
    assert e.value.code == 1
    assert scratch.read_bytes() == before
    history = json.loads((tmp_path / "runs" / "learning.json").read_text())
    assert "no phase" in history["error"]
    assert "put back" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        module.main(["--gait", "bound", "--window", "5", "9"])
    assert "--window must lie inside" in capsys.readouterr().err
