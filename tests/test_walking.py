import json

import numpy as np
import pytest

from cpg_drake.cli import main
from cpg_drake.simulation.run import RunScenario
from cpg_drake.simulation.metrics import CriteriaConfig
from cpg_drake.simulation.scenarios import (LoadScenario, ScenarioNames,
                                            WithFields)


def _Short(name, duration, change_at=None):
    """The named scenario, cut short; its success criteria (which judge a
    whole run) are dropped, the fall checks stay."""
    s = LoadScenario(None, name)
    s.duration_s = duration
    s.criteria = CriteriaConfig()
    for c in s.commands:
        c.time_s = change_at if change_at is not None else duration / 2
    return s


def test_short_flat_trot_makes_progress_without_falling(tmp_path):
    s = LoadScenario(scenario_text="{duration_s: 3.0}")
    result = RunScenario(s, tmp_path, "trot_3s")
    m = result.metrics
    assert m["success"] and not m["fell"], m["failure_reason"]
    # The speed ramps up over 1.5 s; then it trots at ≈ 1 m/s.
    assert m["distance_m"] > 1.8
    assert m["lateral_drift_m"] < 0.2
    assert m["max_abs_roll_deg"] < 5 and m["max_abs_pitch_deg"] < 5
    written = json.loads((tmp_path / "metrics.json").read_text())
    assert written["distance_m"] == pytest.approx(m["distance_m"])
    for key in ("scenario", "success", "fell", "failure_reason",
                "sim_time_s", "wall_time_s", "realtime_factor",
                "commanded_speed_mps", "distance_m", "mean_speed_mps",
                "lateral_drift_m", "max_abs_roll_deg", "max_abs_pitch_deg"):
        assert key in written
    assert (tmp_path / "rpy.png").stat().st_size > 10_000
    logs = np.load(tmp_path / "logs.npz", allow_pickle=False)
    assert logs["body_pose_rpy"].shape[0] == 6
    assert logs["joint_state"].shape[0] == 32
    assert logs["foot_forces"].shape[0] == 12
    assert logs["neurons_knee"].shape[0] == 8
    # Feet carry the robot's weight (150 kg).
    total_fz = logs["foot_forces"][2::3].sum(axis=0)
    assert np.mean(total_fz[logs["t"] > 1.0]) == pytest.approx(150 * 9.81,
                                                               rel=0.1)


@pytest.mark.parametrize("name", ScenarioNames())
def test_every_named_scenario_smoke(name):
    s = LoadScenario(None, name)
    # The continuous-plant cross-check runs at ~0.02x real time.
    duration = 0.6 if s.plant_config.time_step > 0 else 0.05
    result = RunScenario(_Short(name, duration, change_at=duration / 2),
                         None, name)
    m = result.metrics
    assert m["sim_time_s"] == pytest.approx(duration)
    assert m["failure_reason"] is None, m["failure_reason"]


def _UnexplainedCommandSteps(logs):
    """|Δq - q̇ Δt| between log samples: what the commanded velocity does
    not explain. A jump in the joint commands shows up here."""
    t = logs["t"]
    q, v = logs["joint_command"][:16], logs["joint_command"][16:]
    dt = np.diff(t)
    predicted = 0.5 * (v[:, 1:] + v[:, :-1]) * dt      # trapezoid
    return t[1:], np.max(np.abs(np.diff(q, axis=1) - predicted), axis=0)


_NO_REFLEXES = {"reflexes.rpy.enabled": False,
                "reflexes.collision.enabled": False,
                "reflexes.body_balance.enabled": False}


def test_run_time_speed_change_is_continuous():
    # Reflexes off: this checks the CPG's blending, not the reflexes.
    s = WithFields(_Short("speed_change", 4.0, change_at=2.0), _NO_REFLEXES)
    s.output.log_period_s = 0.002
    result = RunScenario(s)
    t, unexplained = _UnexplainedCommandSteps(result.logs)
    steady = unexplained[(t > 1.6) & (t < 2.0)].max()
    assert unexplained[t > 2.0].max() < max(2 * steady, 1e-3)
    assert result.metrics["success"], result.metrics["failure_reason"]
    pose = result.logs["body_pose_rpy"]
    tt = result.logs["t"]
    late = tt > 3.4
    assert np.polyfit(tt[late], pose[0][late], 1)[0] > 0.7   # speeding up


def test_run_time_gait_change_is_continuous():
    s = WithFields(_Short("gait_change", 4.0, change_at=1.5), _NO_REFLEXES)
    s.output.log_period_s = 0.002
    result = RunScenario(s)
    commander = result.built.commander
    assert commander.Gait(commander.GetMyContextFromRoot(
        result.simulator.get_context())) == "walk"
    t, unexplained = _UnexplainedCommandSteps(result.logs)
    steady = unexplained[(t > 1.0) & (t < 1.5)].max()
    assert unexplained[t > 1.5].max() < max(2 * steady, 1e-3)
    assert not result.metrics["fell"], result.metrics["failure_reason"]


def test_run_command(tmp_path, capsys):
    code = main(["run", "--duration", "0.5", "--out", str(tmp_path)])
    assert code == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["success"]
    assert "default: success" in capsys.readouterr().out


def test_failed_run_still_writes_its_metrics(tmp_path, capsys):
    # flat_trot judges 20 s of walking; cut to 0.5 s it cannot pass.
    code = main(["run", "--scenario", "flat_trot", "--duration", "0.5",
                 "--out", str(tmp_path)])
    assert code == 1
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["success"] is False and not metrics["fell"]
    assert "criteria not met" in metrics["failure_reason"]
    assert metrics["checks"]["progress"] is False
    assert "FAILED" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["run", "--scenario", "nope"], "unknown scenario 'nope'"),
    (["run", "--scenario-text", "{speed_mps: 9}"], "speed_mps = 9"),
    (["run", "--duration", "-2"], "duration"),
    (["run", "--scenario-file", "x.yaml"], "--scenario-name"),
])
def test_run_command_bad_input_is_one_line(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_html_replay(tmp_path):
    from pydrake.geometry import Meshcat, MeshcatParams
    params = MeshcatParams()
    params.host = "localhost"
    meshcat = Meshcat(params)
    s = LoadScenario(scenario_text="{duration_s: 0.3}")
    result = RunScenario(s, tmp_path, "replay", meshcat=meshcat, html=True)
    assert result.metrics["failure_reason"] is None
    html = (tmp_path / "replay.html").read_text()
    assert len(html) > 10_000 and "meshcat" in html.lower()
