"""The Hopf CPG (``cpg_drake.cpg.hopf``): its equations against the closed
form with fixed ports, its limit cycle (amplitude √μ, the Table I phase lags
from a perturbed start), the duty factor of its phase, the robot walking
with it through a plain Simulator, and ``cpg-drake compare --quick``."""

import math

import numpy as np
import pytest
from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                      SimulatorConfig)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from cpg_drake.control.cpg_commander import (CpgConfig, MakeCpgParams,
                                             MakeHopfParams)
from cpg_drake.cpg.fourier import FourierSeries
from cpg_drake.cpg.gaits import GAITS, GetGait
from cpg_drake.cpg.hopf import (BETA0, DELTA0, PSI0, R0, STATE_SIZE,
                                AngleFromPhase, HopfCpg, HopfParams,
                                PhaseFromAngle, ReflexRate)
from cpg_drake.cpg.kernel import TargetsSize
from cpg_drake.cpg.params import CpgParams, MakeTargets
from cpg_drake.cpg.unit import CpgUnit

EULER = SimulatorConfig(integration_scheme="explicit_euler",
                        max_step_size=1e-3, use_error_control=False)


def _TrotParams(speed=1.0, **kwargs):
    config = CpgConfig(**kwargs)
    params = MakeCpgParams(config, speed)
    return config, params


def _Hopf(params, duty=0.6, **kwargs):
    hp = HopfParams(duty_factor=duty, reflex_rate_per_s=ReflexRate(params[0]),
                    **kwargs)
    return HopfCpg(params, hp)


def _Wrap(x):
    return np.mod(np.asarray(x) + math.pi, 2 * math.pi) - math.pi


def test_ports_and_default_state():
    _, params = _TrotParams()
    hopf = _Hopf(params)
    inputs = [hopf.get_input_port(i).get_name()
              for i in range(hopf.num_input_ports())]
    assert inputs == ["targets_hip_roll", "targets_hip_pitch",
                      "targets_knee", "targets_ankle", "reflex",
                      "phase_feedback", "k_vector", "oscillator_input"]
    assert hopf.get_targets_input_port(2).size() == TargetsSize(6)
    assert hopf.get_reflex_input_port().size() == 16
    outputs = [hopf.get_output_port(i).get_name()
               for i in range(hopf.num_output_ports())]
    assert outputs == ["desired_state", "desired_state_hip_roll",
                       "desired_state_hip_pitch", "desired_state_knee",
                       "desired_state_ankle", "position", "phase",
                       "cpg_state"]
    assert hopf.get_desired_state_output_port().size() == 32
    context = hopf.CreateDefaultContext()
    assert context.num_continuous_states() == STATE_SIZE
    # Trot: LF and RH touch down at t = 0, RF and LH half a period later.
    np.testing.assert_allclose(hopf.get_phase_output_port().Eval(context),
                               [0.0, 0.5, 0.5, 0.0], atol=1e-12)
    # The same first pose as the paper's units (the robot starts in it).
    for k, p in enumerate(params):
        unit = CpgUnit(p)
        np.testing.assert_allclose(
            hopf.get_desired_state_output_port(k).Eval(context)[:4],
            unit.get_position_output_port().Eval(
                unit.CreateDefaultContext()), atol=1e-12)
    assert hopf.ReflexTimeConstant() == pytest.approx(
        CpgUnit(params[0]).ReflexTimeConstant())


def test_phase_map_round_trip():
    s = np.linspace(0, 0.999, 50)
    for beta in (0.5, 0.6, 0.75):
        theta = AngleFromPhase(s, beta)
        np.testing.assert_allclose(PhaseFromAngle(theta, beta), s,
                                   atol=1e-12)
        # Stance (s < β) is the half where sin θ <= 0.
        assert np.all((np.sin(theta) <= 1e-12) == (s < beta))
    assert AngleFromPhase(0.0, 0.6) == pytest.approx(math.pi)


def test_derivatives_and_commands_match_the_closed_form():
    _, params = _TrotParams()
    hp = HopfParams(duty_factor=0.6, reflex_rate_per_s=ReflexRate(params[0]),
                    coupling=0.7, convergence=20.0, mu=1.3,
                    duty_factors=(0.75, 0.6, 0.6, 0.5, 0.5, 0.5))
    hopf = HopfCpg(params, hp)
    context = hopf.CreateDefaultContext()
    rng = np.random.default_rng(4)
    z = context.get_continuous_state_vector().CopyToVector()
    z[R0:R0 + 4] = [0.8, 1.2, 1.0, 1.1]
    z[PSI0:PSI0 + 4] += rng.uniform(-1, 1, 4) + 2 * np.pi * 3
    z[DELTA0:DELTA0 + 16] = 0.05 * rng.normal(size=16)
    z[BETA0:BETA0 + 2] = [0.65, 0.1]
    context.SetContinuousState(z)
    context.SetTime(0.37)
    reflex = rng.normal(size=16)
    feedback = np.array([0.5, -1.0, 0.0, 2.0])
    kick = np.array([3.0, 0.0, -2.0, 1.0])
    hopf.get_reflex_input_port().FixValue(context, reflex)
    hopf.get_phase_feedback_input_port().FixValue(context, feedback)
    hopf.get_oscillator_input_port().FixValue(context, kick)
    hopf.get_k_vector_input_port().FixValue(context, [0.0, 0.5, 0.5, 0.0])
    derivatives = hopf.AllocateTimeDerivatives()
    hopf.CalcTimeDerivatives(context, derivatives)
    zdot = derivatives.CopyToVector()

    # The equations in the Hopf angle θ, as Righetti-Ijspeert and CPG-RL
    # write them, then turned into the gait phase ψ = 2π s(θ).
    r, psi = z[R0:R0 + 4], z[PSI0:PSI0 + 4]
    beta, beta_dot = z[BETA0], z[BETA0 + 1]
    omega = 2 * np.pi / params[0].period
    f = np.array(params[0].phase_offsets)
    theta = AngleFromPhase(psi / (2 * np.pi), beta)
    swing = np.sin(theta) > 0
    omega_i = np.where(swing, omega / (2 * (1 - beta)), omega / (2 * beta))
    theta_dot = omega_i + (omega_i / omega) * feedback
    for i in range(4):
        for j in range(4):
            if i != j:
                theta_dot[i] += r[j] * 0.7 * np.sin(
                    theta[j] - theta[i] - 2 * np.pi * (f[j] - f[i]))
    ds_dtheta = np.where(swing, (1 - beta) / np.pi, beta / np.pi)
    psi_dot = 2 * np.pi * ds_dtheta * theta_dot - kick * np.sin(psi) / r
    r_dot = 20.0 * (1.3 - r ** 2) * r + kick * np.cos(psi)
    np.testing.assert_allclose(zdot[R0:R0 + 4], r_dot, rtol=1e-12)
    np.testing.assert_allclose(zdot[PSI0:PSI0 + 4], psi_dot, rtol=1e-12)
    delta = z[DELTA0:DELTA0 + 16]
    lam = ReflexRate(params[0])
    np.testing.assert_allclose(zdot[DELTA0:DELTA0 + 16],
                               -lam * delta + reflex, rtol=1e-12)
    # β follows the walk's 0.75 (gait index 0), critically damped.
    k = 6.0
    np.testing.assert_allclose(zdot[BETA0:BETA0 + 2],
                               [beta_dot, k * k * (0.75 - beta) -
                                2 * k * beta_dot], rtol=1e-12)

    # Commands: the patterns at s, the oscillating part scaled by r/√μ,
    # plus the reflex offsets.
    desired = hopf.get_desired_state_output_port().Eval(context)
    s = psi / (2 * np.pi)
    for kt, p in enumerate(params):
        for i in range(4):
            fs = FourierSeries(p.a[i], p.b[i], 1.0)
            wave = fs.Evaluate(np.array([s[i]]))[0] - p.a[i, 0]
            q = p.a[i, 0] + r[i] / np.sqrt(1.3) * wave + delta[4 * kt + i]
            assert desired[8 * kt + i] == pytest.approx(q, abs=1e-12)
    # The rates are the time derivative of the commands along the state's.
    eps = 1e-7
    ahead = hopf.CreateDefaultContext()
    ahead.SetTime(0.37 + eps)
    ahead.SetContinuousState(z + eps * zdot)
    for port, value in ((hopf.get_reflex_input_port(), reflex),
                        (hopf.get_phase_feedback_input_port(), feedback),
                        (hopf.get_oscillator_input_port(), kick)):
        port.FixValue(ahead, value)
    hopf.get_k_vector_input_port().FixValue(ahead, [0.0, 0.5, 0.5, 0.0])
    later = hopf.get_desired_state_output_port().Eval(ahead)
    for kt in range(4):
        q0 = desired[8 * kt:8 * kt + 4]
        q1 = later[8 * kt:8 * kt + 4]
        np.testing.assert_allclose(desired[8 * kt + 4:8 * kt + 8],
                                   (q1 - q0) / eps, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(hopf.get_phase_output_port().Eval(context),
                               np.mod(s, 1.0), atol=1e-12)
    # A non-finite input raises, naming the system.
    hopf.get_reflex_input_port().FixValue(context, np.full(16, np.nan))
    with pytest.raises(RuntimeError, match="non-finite"):
        hopf.CalcTimeDerivatives(context, derivatives)


def _FreeRun(hopf, duration, z0=None):
    builder = DiagramBuilder()
    builder.AddSystem(hopf)
    log = LogVectorOutput(hopf.get_cpg_state_output_port(), builder, 1e-3)
    plog = LogVectorOutput(hopf.get_phase_output_port(), builder, 1e-3)
    qlog = LogVectorOutput(hopf.get_desired_state_output_port(), builder,
                           1e-3)
    diagram = builder.Build()
    sim = Simulator(diagram)
    ApplySimulatorConfig(EULER, sim)
    if z0 is not None:
        hopf.GetMyMutableContextFromRoot(
            sim.get_mutable_context()).SetContinuousState(z0)
    sim.AdvanceTo(duration)
    c = sim.get_context()
    return (log.FindLog(c).sample_times(), log.FindLog(c).data(),
            plog.FindLog(c).data(), qlog.FindLog(c).data())


@pytest.mark.parametrize("gait", sorted(GAITS))
def test_limit_cycle_from_a_perturbed_start(gait):
    """Amplitude √μ and the Table I phase lags, exactly with β = 0.5 (the
    biases are then consistent with the cycle), from amplitudes and phases
    off the cycle."""
    g = GetGait(gait)
    _, params = _TrotParams()
    params = [CpgParams(network=p.network, a=p.a, b=p.b, period=p.period,
                        phase_offsets=g.phase_offsets) for p in params]
    hopf = _Hopf(params, duty=0.5, coupling=1.0, mu=2.0)
    z0 = hopf.CreateDefaultContext().get_continuous_state_vector() \
        .CopyToVector()
    rng = np.random.default_rng(1)
    z0[R0:R0 + 4] = [0.3, 2.5, 1.0, 0.1]
    z0[PSI0:PSI0 + 4] += rng.uniform(-1.2, 1.2, 4)
    t, z, phase, _ = _FreeRun(hopf, 8.0, z0)
    end = t > 7.0
    np.testing.assert_allclose(z[R0:R0 + 4, end], np.sqrt(2.0), atol=1e-6)
    lags = phase[:, end] - phase[[0], end]
    want = (np.array(g.phase_offsets) - g.phase_offsets[0])[:, None]
    err = np.mod(lags - want + 0.5, 1.0) - 0.5
    assert np.max(np.abs(err)) < 1e-3, (gait, np.max(np.abs(err)))
    # The period is the commanded one.
    psi = z[PSI0, end]
    rate = np.polyfit(t[end], psi, 1)[0]
    assert rate == pytest.approx(2 * np.pi / params[0].period, rel=1e-4)


def test_duty_factor_of_the_phase():
    """Each leg's stance (gait phase < β, the Hopf angle in [π, 2π)) takes
    β of the cycle: exactly uncoupled, and within 1% of the cycle for the
    coupled trot (β = 0.6) and walk (β = 0.75) at the default coupling."""
    for gait, duty, coupling, tol in (("trot", 0.6, 0.0, 2e-3),
                                      ("trot", 0.6, 0.25, 0.01),
                                      ("walk", 0.75, 0.25, 0.01)):
        g = GetGait(gait)
        _, params = _TrotParams()
        params = [CpgParams(network=p.network, a=p.a, b=p.b,
                            period=p.period, phase_offsets=g.phase_offsets)
                  for p in params]
        hopf = _Hopf(params, duty=duty, coupling=coupling)
        t, z, phase, _ = _FreeRun(hopf, 6.0)
        steady = t > 2.0
        beta = z[BETA0, steady]
        np.testing.assert_allclose(beta, duty)
        theta = AngleFromPhase(phase[:, steady], duty)
        stance = phase[:, steady] < duty
        clear = np.abs(np.sin(theta)) > 1e-9      # not on a switch
        assert np.all((stance == (np.sin(theta) < 0))[clear])
        # Fraction of time in stance over whole cycles.
        psi = z[PSI0:PSI0 + 4, steady]
        cycles = np.floor((psi - psi[:, [0]]) / (2 * np.pi))
        whole = cycles < cycles[:, [-1]]
        for i in range(4):
            fraction = np.mean(stance[i, whole[i]])
            assert fraction == pytest.approx(duty, abs=tol), (gait, i)


def test_a_reflex_moves_its_joint_command_at_its_rate():
    _, params = _TrotParams()
    hopf = _Hopf(params)
    context = hopf.CreateDefaultContext()
    lam = ReflexRate(params[0])
    reflex = np.zeros(16)
    reflex[9] = 2.0
    hopf.get_reflex_input_port().FixValue(context, reflex)
    base = hopf.CreateDefaultContext()
    # At onset the commanded angle moves at r rad/s more.
    v_r = hopf.get_desired_state_output_port().Eval(context)
    v_0 = hopf.get_desired_state_output_port().Eval(base)
    diff = v_r - v_0
    assert diff[8 * 2 + 4 + 1] == pytest.approx(2.0)   # knee, RF rate
    assert np.count_nonzero(np.abs(diff) > 1e-12) == 1
    assert lam == pytest.approx(1.0 / CpgUnit(params[0])
                                .ReflexTimeConstant())


def test_targets_drive_it_as_they_drive_the_units():
    """The targets it gets from a port are the defaults it has unconnected,
    and a gait change in them moves its phase lags to the new gait."""
    from cpg_drake.cpg.params import PackNetwork, Retarget
    from cpg_drake.cpg.shipped_networks import LoadGaitNetwork
    _, params = _TrotParams()
    hopf = _Hopf(params, coupling=1.0,
                 duty_factors=(0.6,) * len(GAITS))
    context = hopf.CreateDefaultContext()
    default = hopf.get_desired_state_output_port().Eval(context).copy()
    for k, p in enumerate(params):
        hopf.get_targets_input_port(k).FixValue(context, MakeTargets(p))
    np.testing.assert_allclose(
        hopf.get_desired_state_output_port().Eval(context), default)
    walk = GetGait("walk")
    network = PackNetwork(LoadGaitNetwork("walk", "trained", 0.5), 0.5)
    builder = DiagramBuilder()
    builder.AddSystem(hopf)
    from pydrake.systems.primitives import ConstantVectorSource
    for k, p in enumerate(params):
        P = Retarget(MakeTargets(p), 0.2, 0.5,
                     phase_offsets=walk.phase_offsets, network=network)
        source = builder.AddSystem(ConstantVectorSource(P))
        builder.Connect(source.get_output_port(),
                        hopf.get_targets_input_port(k))
    log = LogVectorOutput(hopf.get_phase_output_port(), builder, 1e-3)
    diagram = builder.Build()
    sim = Simulator(diagram)
    ApplySimulatorConfig(EULER, sim)
    sim.AdvanceTo(6.0)
    phase = log.FindLog(sim.get_context()).data()[:, -500:]
    want = (np.array(walk.phase_offsets) - walk.phase_offsets[0])[:, None]
    err = np.mod(phase - phase[[0]] - want + 0.5, 1.0) - 0.5
    # β = 0.6 here, so the lags hold within the coupling's distortion.
    assert np.max(np.abs(err)) < 0.03


def test_hopf_params_reject_bad_values():
    with pytest.raises(ValueError, match="duty factors"):
        HopfParams(duty_factor=1.0, reflex_rate_per_s=10.0)
    with pytest.raises(ValueError, match="coupling"):
        HopfParams(duty_factor=0.5, reflex_rate_per_s=10.0, coupling=-1.0)
    with pytest.raises(ValueError, match="one value per gait"):
        HopfParams(duty_factor=0.5, reflex_rate_per_s=10.0,
                   duty_factors=(0.5, 0.6))
    config = CpgConfig(model="hopf")
    hp = MakeHopfParams(config, MakeCpgParams(config, 1.0))
    assert hp.duty_factor == 0.6 and hp.duty_factors[0] == 0.75
    with pytest.raises(ValueError, match="cpg.model"):
        CpgConfig(model="matsuoka").Validate()


# --- On the robot ------------------------------------------------------------

def test_a_plain_simulator_walks_the_trot_with_the_hopf_cpg(tmp_path):
    """MakeQuadrupedDiagram with cpg.model: hopf, its default context and one
    AdvanceTo: the trot at 0.5 m/s for 3 s, without falling; and it is the
    run of ``cpg-drake run``."""
    from cpg_drake.cli import main
    from cpg_drake.simulation.diagram import MakeQuadrupedDiagram
    from cpg_drake.simulation.scenarios import LoadScenario
    text = "{cpg: {model: hopf}, speed_mps: 0.5, duration_s: 3.0}"
    scenario = LoadScenario(scenario_text=text)
    built = MakeQuadrupedDiagram(scenario)
    assert built.hopf is not None and built.units == []
    names = {built.diagram.GetSystems()[i].get_name()
             for i in range(len(built.diagram.GetSystems()))}
    assert "hopf_cpg" in names and "cpg_knee" not in names
    simulator = Simulator(built.diagram)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    status = simulator.AdvanceTo(scenario.duration_s)
    assert "fell" not in status.message()
    context = simulator.get_context()
    assert context.get_time() == pytest.approx(3.0)
    logs = built.Logs(context)
    pose = logs["body_pose_rpy"]
    # The speed ramps up over 1.5 s, then 0.5 m/s: 1.125 m commanded.
    assert pose[0, -1] > 0.8
    assert np.max(np.abs(pose[3])) < np.radians(5)
    assert np.max(np.abs(pose[1])) < 0.1
    assert logs["hopf_state"].shape[0] == STATE_SIZE
    assert "neurons_knee" not in logs
    # The amplitudes stay on the cycle; the phases run at 2 Hz.
    np.testing.assert_allclose(logs["hopf_state"][R0:R0 + 4], 1.0,
                               atol=1e-6)
    # cpg-drake run makes the same run.
    assert main(["run", "--scenario-text", text, "--out",
                 str(tmp_path)]) == 0
    logged = np.load(tmp_path / "logs.npz")["body_pose_rpy"]
    np.testing.assert_allclose(logged[:2, -1], pose[:2, -1], atol=1e-9)


def test_gait_change_on_the_robot_is_continuous_with_the_hopf_cpg():
    """Trot to walk at 1.5 s (the rhythm generator alone, reflex offsets off):
    the commander's targets and k vector drive the
    Hopf system, the joint commands stay continuous, no fall."""
    from cpg_drake.simulation.run import RunScenario
    from cpg_drake.simulation.scenarios import LoadScenario
    scenario = LoadScenario(None, "gait_change", """{
        cpg: {model: hopf}, duration_s: 4.0,
        commands: [{time_s: 1.5, gait: walk}],
        reflexes: {rpy: {enabled: false}, collision: {enabled: false},
                   body_balance: {enabled: false}, posture: {enabled: false},
                   foot_placement: {enabled: false},
                   stumble: {enabled: false}, yaw_stroke: {enabled: false},
                   contact_phase: {enabled: false}},
        criteria: {min_progress_ratio: 0.0},
        output: {log_period_s: 0.002}}""")
    result = RunScenario(scenario)
    assert not result.metrics["fell"], result.metrics["failure_reason"]
    commander = result.built.commander
    context = result.simulator.get_context()
    assert commander.Gait(commander.GetMyContextFromRoot(context)) == "walk"
    hopf = result.built.hopf
    assert hopf.DutyFactor(hopf.GetMyContextFromRoot(context)) == \
        pytest.approx(0.75, abs=0.01)
    logs = result.logs
    t = logs["t"]
    q, v = logs["joint_command"][:16], logs["joint_command"][16:]
    steps = np.max(np.abs(np.diff(q, axis=1) - 0.5 * (v[:, 1:] + v[:, :-1])
                          * np.diff(t)), axis=0)
    steady = steps[(t[1:] > 1.0) & (t[1:] < 1.5)].max()
    assert steps[t[1:] > 1.5].max() < max(2 * steady, 1e-3)


def test_compare_quick_writes_its_report(tmp_path):
    """``cpg-drake compare --quick``: every part, cut down, into compare.md,
    compare.json and the figures."""
    import json

    from cpg_drake.cli import main
    from cpg_drake.studies.compare import MODELS, PARTS
    out = tmp_path / "compare"
    assert main(["compare", "--quick", "--out", str(out),
                 "--no-progress"]) == 0
    result = json.loads((out / "compare.json").read_text())
    assert result["quick"] and result["parts"] == list(PARTS)
    for part in PARTS:
        assert part in result, part
    for model in MODELS:
        assert len(result["perturbation"][model]["cases"]) == 5
        assert result["bench"][model]["full_wall_per_sim_s"] > 0
        for trial in ("slope_12deg", "push_2000N", "rock_bars"):
            assert result["trials"][trial][model]["status"] == "ok"
    # The Hopf model reproduces the App. B pattern (β = 0.5) exactly.
    app_b = result["patterns"][0]["models"]
    assert app_b["hopf"]["rmse_rad"] < 1e-9
    assert app_b["tran2009"]["rmse_rad"] < 5e-3
    for row in result["transitions"]:
        for model in MODELS:
            assert row["models"][model]["max_jump_rad"] < 1e-3
    for sweep in ("push_sides", "rock_bar_seeds"):
        for model in MODELS:
            s = result["sweeps"][sweep][model]
            assert s["completed"] == 1
            low, high = s["wilson_95"]
            assert 0 <= low <= high <= 1
    # The Hopf side's sweep ran with the overrides.
    assert result["sweeps"]["push_sides"]["hopf"]["overrides"]["cpg"] == \
        {"model": "hopf"}
    md = (out / "compare.md").read_text()
    assert "Quick check" in md and "| rock_bars |" in md
    for name in ("perturbation", "patterns", "transitions", "trials",
                 "robustness"):
        assert (out / f"{name}.png").stat().st_size > 10_000


def test_robustness_figure_takes_all_and_none_succeeded(tmp_path):
    """At n/n the interval's top is the rate to rounding: no negative
    error bar (matplotlib refuses one)."""
    from cpg_drake.studies.compare import PlotRobustness
    from cpg_drake.studies.validate import WilsonInterval
    low, _ = WilsonInterval(8, 8)
    sweeps = {"push_sides": {
        # An interval computed elsewhere may end a rounding under 1.
        "tran2009": {"success_rate": 1.0, "successes": 8, "completed": 8,
                     "wilson_95": (low, 1.0 - 1e-16)},
        "hopf": {"success_rate": 0.0, "successes": 0, "completed": 8,
                 "wilson_95": WilsonInterval(0, 8)}}}
    path = PlotRobustness(sweeps, tmp_path / "robustness.png")
    assert path.stat().st_size > 5_000
