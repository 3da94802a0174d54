import json
import re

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
    s.criteria = CriteriaConfig(min_progress_ratio=0.0)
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
    # Each leg's CPG phase: in [0, 1), the trot's diagonals half a cycle
    # apart, running at about 1 / T = 2 cycles/s (the contact-driven phase
    # moves it a little).
    phase, t = logs["leg_phase"], logs["t"]
    assert phase.shape[0] == 4 and phase.min() >= 0 and phase.max() < 1
    late = t > 2.0
    turns = np.unwrap(2 * np.pi * phase[0, late]) / (2 * np.pi)
    rate = (turns[-1] - turns[0]) / (t[late][-1] - t[late][0])
    assert rate == pytest.approx(2.0, rel=0.15)
    lag = np.mod(phase[1, late] - phase[0, late], 1.0)
    assert np.median(np.abs(lag - 0.5)) < 0.05
    # Feet carry the robot's weight (150 kg).
    total_fz = logs["foot_forces"][2::3].sum(axis=0)
    assert np.mean(total_fz[logs["t"] > 1.0]) == pytest.approx(150 * 9.81,
                                                               rel=0.1)


@pytest.mark.parametrize("name", ScenarioNames())
def test_every_named_scenario_smoke(name):
    """Each named scenario, cut short, meets its own criteria as far as the
    time simulated can judge them (its commands moved into the window, a
    push kept in it). The drift per 10 m is not judged on the 1-4 m of a
    short run (a sideways step at the start counts 3-10 times); the full
    runs judge it (test_gait_scenarios_full, slow)."""
    s = LoadScenario(None, name)
    continuous = s.plant_config.time_step == 0
    # The continuous-plant cross-check runs at ~0.02x real time.
    duration = 0.05 if continuous else (
        s.pushes[0].time_s + 1.5 if s.pushes else 4.0)
    s.duration_s = duration
    s.criteria.max_lateral_drift_per_10m = None
    for c in s.commands:
        c.time_s = min(c.time_s, 1.8)
    result = RunScenario(s, None, name)
    m = result.metrics
    assert m["sim_time_s"] == pytest.approx(duration)
    assert m["success"], m["failure_reason"]
    if s.criteria.min_progress_ratio > 0 and not continuous:
        assert m["checks"]["progress"] is not None   # judged, not skipped


@pytest.mark.slow
@pytest.mark.parametrize("name", ["pace_flat", "bound_flat", "jump_flat",
                                  "pronk_flat"])
def test_gait_scenarios_full(name):
    """Issue 14: each gait's flat scenario, whole (20 s), meets its
    criteria: 85% of the commanded distance, drift under 0.5 m per 10 m,
    no fall."""
    s = LoadScenario(None, name)
    assert s.criteria.min_progress_ratio >= 0.85
    assert s.criteria.max_lateral_drift_per_10m <= 0.5
    m = RunScenario(s, None, name).metrics
    assert m["success"], m["failure_reason"]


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
    # Every reflex and foot-offset module off: this checks the CPG's
    # blending, not the modules' answers to the contacts (with the modules
    # on, a 0.014 rad step 0.47 s after the command, against a steady
    # 0.0065, came from them on a fresh install of today's dependencies;
    # the blend alone leaves under 0.1 mrad).
    s = WithFields(_Short("speed_change", 4.0, change_at=2.0), _NO_MODULES)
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


# Every reflex and foot-offset module off: the CPG alone drives the legs.
_NO_MODULES = {**_NO_REFLEXES, **{
    f"reflexes.{m}.enabled": False
    for m in ("posture", "foot_placement", "contact_phase", "stumble",
              "yaw_stroke")}}


def test_run_time_gait_change_blends_the_cpg_continuously():
    """Trot to walk at 1.5 s with every module off: the network, offsets,
    period and patterns blend C¹, so no 2 ms step of the commands is left
    unexplained by their rate (measured: under 0.1 mrad)."""
    s = WithFields(_Short("gait_change", 4.0, change_at=1.5), _NO_MODULES)
    s.output.log_period_s = 0.002
    result = RunScenario(s)
    commander = result.built.commander
    assert commander.Gait(commander.GetMyContextFromRoot(
        result.simulator.get_context())) == "walk"
    t, unexplained = _UnexplainedCommandSteps(result.logs)
    assert unexplained[t > 1.5].max() < 1e-3
    assert not result.metrics["fell"], result.metrics["failure_reason"]


def test_run_time_gait_change_with_the_modules_is_continuous():
    """The same change with the default controller's modules, judged as the
    transition matrix judges it (scripts/gait_transitions.py): the blend
    and 0.5 s after it, against twice the larger of the two gaits' own
    steady steps (the modules' offsets make steps of their own: the
    walk's stumble correction, 0.024 rad in this run's last second)."""
    s = WithFields(_Short("gait_change", 4.0, change_at=1.5), _NO_REFLEXES)
    s.output.log_period_s = 0.002
    result = RunScenario(s)
    blend = s.cpg.gait_transition_s
    t, unexplained = _UnexplainedCommandSteps(result.logs)
    steady = max(unexplained[(t > 0.5) & (t <= 1.5)].max(),
                 unexplained[t > t[-1] - 1.0].max())
    window = (t > 1.5) & (t <= 1.5 + blend + 0.5)
    assert unexplained[window].max() < 2 * steady
    assert not result.metrics["fell"], result.metrics["failure_reason"]


def test_run_command(tmp_path, capsys):
    code = main(["run", "--duration", "0.5", "--out", str(tmp_path)])
    assert code == 0
    assert json.loads((tmp_path / "metrics.json").read_text())["success"]
    assert "default: success" in capsys.readouterr().out


def test_failed_run_still_writes_its_metrics(tmp_path, capsys):
    # Nobody walks 1.9 times the commanded distance.
    code = main(["run", "--scenario", "flat_trot", "--duration", "2.5",
                 "--scenario-text", "{criteria: {min_progress_ratio: 1.9}}",
                 "--out", str(tmp_path)])
    assert code == 1
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["success"] is False and not metrics["fell"]
    assert metrics["checks"]["progress"] is False
    # The message says which limit was missed by how much.
    assert re.search(r"criteria not met: progress \d\.\d\d < 1\.90 \("
                     r"\d\.\d\d m of the \d\.\d\d m commanded\)",
                     metrics["failure_reason"]), metrics["failure_reason"]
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


# --- The diagram is the whole controller -------------------------------------

# Each run is cut to 1.5 s past its event (the gait change moved from 8 s to
# 3.5 s, the push at 4 s) to keep the default suite under its budget;
# speed_change (the same commands system as gait_change) runs whole, slow.
@pytest.mark.parametrize("name, text", [
    pytest.param("speed_change", "{}", marks=pytest.mark.slow),
    ("gait_change",
     "{duration_s: 5.0, commands: [{time_s: 3.5, gait: walk}]}"),
    ("push_2000N", "{duration_s: 5.5}")])
def test_a_plain_simulator_runs_the_same_as_cpg_drake_run(name, text,
                                                          tmp_path):
    """MakeQuadrupedDiagram plus one AdvanceTo from the default context is
    the run of `cpg-drake run`: commands, supervisor and pushes included."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    from cpg_drake.simulation.diagram import MakeQuadrupedDiagram
    assert main(["run", "--scenario", name, "--scenario-text", text,
                 "--out", str(tmp_path)]) in (0, 1)
    logged = np.load(tmp_path / "logs.npz")["body_pose_rpy"][:2, -1]

    scenario = LoadScenario(None, name, text)
    # The events happen inside the run.
    assert all(c.time_s < scenario.duration_s for c in scenario.commands)
    assert all(p.time_s < scenario.duration_s for p in scenario.pushes)
    built = MakeQuadrupedDiagram(scenario)
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.AdvanceTo(scenario.duration_s)
    plant_context = built.plant.GetMyContextFromRoot(simulator.get_context())
    xy = built.plant.GetPositions(plant_context)[
        built.indices.base_q_index[4:6]]
    # The run walked (a standing robot would also agree with itself).
    assert xy[0] > 0.4 * scenario.speed_mps * scenario.duration_s
    np.testing.assert_allclose(xy, logged, atol=0.01)


def test_a_cloned_context_resumes_the_same_run():
    """Everything that changes during a run is in the context: a copy taken
    mid-run (during the supervisor's steering and a speed change) and
    resumed in a new simulator ends where the original does."""
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    from cpg_drake.simulation.diagram import MakeQuadrupedDiagram
    scenario = _Short("speed_change", 3.0, change_at=1.8)
    built = MakeQuadrupedDiagram(scenario)

    def NewSimulator(context=None):
        simulator = Simulator(built.diagram)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        if context is not None:
            # (after ApplySimulatorConfig, which sets the time to zero)
            simulator.reset_context(context)
        return simulator
    original = NewSimulator()
    # Between two plant steps, so no event is pending at the copy's time.
    original.AdvanceTo(2.0005)
    copy = original.get_context().Clone()
    original.AdvanceTo(3.0)
    resumed = NewSimulator(copy)
    resumed.AdvanceTo(3.0)
    a, b = original.get_context(), resumed.get_context()
    groups = a.get_discrete_state().num_groups()
    assert groups > 4    # plant, supervisor, commander, ...
    for i in range(groups):
        np.testing.assert_array_equal(a.get_discrete_state(i).CopyToVector(),
                                      b.get_discrete_state(i).CopyToVector())
    np.testing.assert_array_equal(
        a.get_continuous_state_vector().CopyToVector(),
        b.get_continuous_state_vector().CopyToVector())
    commander = built.commander
    k = commander.KVector(commander.GetMyContextFromRoot(
        resumed.get_context()))
    assert k["command_mps"] == 1.0      # the command at 1.8 s is in the copy
