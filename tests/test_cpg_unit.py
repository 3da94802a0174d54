import numpy as np
import pytest
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from cpg_drake.cpg.construction import ConstructNetwork
from cpg_drake.cpg.fourier import FourierSeries
from cpg_drake.cpg.gaits import GetGait
from cpg_drake.cpg.kernel import EvaluateCpgUnit, TargetsSize
from cpg_drake.cpg.network import AppendixBPreset
from cpg_drake.cpg.params import (CpgParams, MakeTargets, PackNetwork,
                                  Retarget, StackedCoefficients, WithSigns)
from cpg_drake.cpg.unit import CpgUnit

from cpg_oracle import EvaluateReference

TROT = ConstructNetwork("trot", 1.0)
WALK = ConstructNetwork("walk", 1.0)


def _KneeParams(**kwargs):
    # |a_1| = 0.098 for the App. B knee: a floor below it keeps Eq. 4 exact.
    a, b = AppendixBPreset().KneeCoefficients()
    kwargs.setdefault("reflex_gain_floor", 0.05)
    return CpgParams(network=TROT, a=a, b=b, period=1.0, **kwargs)


def _Pattern(params, t):
    return np.array([FourierSeries(params.a[i], params.b[i], params.period)
                     .Evaluate(t, params.phase_offsets[i] * params.period)
                     for i in range(4)])


def test_ports():
    unit = CpgUnit(_KneeParams(), "knee")
    assert unit.get_name() == "knee"
    assert unit.num_input_ports() == 3
    assert unit.get_phase_feedback_input_port().size() == 4
    assert unit.get_reflex_input_port().get_name() == "reflex"
    assert unit.get_reflex_input_port().size() == 4
    assert unit.get_targets_input_port().get_name() == "targets"
    assert unit.get_targets_input_port().size() == TargetsSize(6)
    names = [unit.get_output_port(i).get_name()
             for i in range(unit.num_output_ports())]
    assert names == ["position", "velocity", "neurons", "phase",
                     "desired_state"]
    assert unit.get_desired_state_output_port().size() == 8
    assert unit.get_position_output_port().size() == 4
    assert unit.get_velocity_output_port().size() == 4
    assert unit.get_neurons_output_port().size() == 8
    context = unit.CreateDefaultContext()
    # Trot: LF and RH touch down at t = 0, RF and LH half a period later.
    np.testing.assert_allclose(unit.get_phase_output_port().Eval(context),
                               [0.0, 0.5, 0.5, 0.0])
    assert context.num_continuous_states() == 8 + 4   # neurons, leg phases


def test_derivatives_and_outputs_match_closed_form():
    params = _KneeParams(regulation_gain=1.5)
    unit = CpgUnit(params)
    context = unit.CreateDefaultContext()
    rng = np.random.default_rng(2)
    z = context.get_continuous_state_vector().CopyToVector()
    z[:8] += 0.3 * rng.normal(size=8)        # off the cycle
    context.SetContinuousState(z)
    r = np.array([0.4, -0.2, 0.0, 1.0])
    unit.get_reflex_input_port().FixValue(context, r)
    derivatives = unit.AllocateTimeDerivatives()
    unit.CalcTimeDerivatives(context, derivatives)
    derivs = derivatives.CopyToVector()

    x = z[:8]
    psi = z[8:]
    n = np.arange(1, 7)
    c, s = np.cos(np.outer(psi, n)), np.sin(np.outer(psi, n))
    net = params.network
    R = np.zeros(8)
    R[:4] = params.regulation_gain * (c[:, 0] - x[:4])
    a1 = params.a[:, 1]                      # |a1| = 0.098 > floor: Eq. 4
    xdot = net.tau * (-x + net.alpha * np.tanh(net.W @ x) + R)
    xdot[:4] += r / a1
    np.testing.assert_allclose(derivs[:8], xdot, rtol=1e-12)
    # The linear oscillators in phase form: ψ̇ = ω.
    np.testing.assert_allclose(derivs[8:], 2 * np.pi / params.period)

    # Eq. 4: θ_i = a_1 x_i + a_0 + b_1 sin φ_1i + Σ_{n≥2} (...)
    a, b = params.a, params.b
    theta = a1 * x[:4] + a[:, 0] + b[:, 1] * s[:, 0] + np.sum(
        a[:, 2:] * c[:, 1:] + b[:, 2:] * s[:, 1:], axis=1)
    np.testing.assert_allclose(
        unit.get_position_output_port().Eval(context), theta, rtol=1e-12)
    np.testing.assert_allclose(
        unit.get_neurons_output_port().Eval(context), x)

    # Reflex scaling: r moves the commanded angle at r rad/s.
    v_r = unit.get_velocity_output_port().Eval(context)
    unit.get_reflex_input_port().FixValue(context, np.zeros(4))
    v_0 = unit.get_velocity_output_port().Eval(context)
    np.testing.assert_allclose(v_r - v_0, r, atol=1e-12)


def _Simulate(unit, duration, targets=None, dt=1e-3):
    """The unit in a diagram, zero reflex, its targets fixed to
    ``targets`` (a run-time change scheduled inside it) or its own."""
    builder = DiagramBuilder()
    builder.AddSystem(unit)
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(zero.get_output_port(), unit.get_reflex_input_port())
    if targets is not None:
        source = builder.AddSystem(ConstantVectorSource(targets))
        builder.Connect(source.get_output_port(),
                        unit.get_targets_input_port())
    log = LogVectorOutput(unit.get_position_output_port(), builder, dt)
    vlog = LogVectorOutput(unit.get_velocity_output_port(), builder, dt)
    diagram = builder.Build()
    sim = Simulator(diagram)
    return diagram, sim, log, vlog


def test_tracks_the_pattern_with_the_gait_phases():
    params = _KneeParams()
    unit = CpgUnit(params)
    diagram, sim, log, vlog = _Simulate(unit, 3.0)
    sim.AdvanceTo(3.0)
    data = log.FindLog(sim.get_context())
    t, theta = data.sample_times(), data.data()
    assert np.sqrt(np.mean((theta - _Pattern(params, t)) ** 2)) < 2e-3
    v = vlog.FindLog(sim.get_context()).data()
    fd = np.gradient(theta, t, axis=1)
    assert np.max(np.abs(v - fd)[:, 2:-2]) < 1e-3


def test_constant_pattern_outputs_a0_and_answers_reflexes():
    a = np.zeros((4, 7))
    a[:, 0] = [0.1, -0.1, 0.2, 0.0]
    params = CpgParams(network=TROT, a=a, b=np.zeros((4, 7)), period=1.0)
    unit = CpgUnit(params)
    context = unit.CreateDefaultContext()
    unit.get_reflex_input_port().FixValue(context, np.zeros(4))
    np.testing.assert_allclose(unit.get_position_output_port().Eval(context),
                               a[:, 0], atol=1e-12)
    v_0 = unit.get_velocity_output_port().Eval(context)
    r = np.array([0.5, 0.0, -0.5, 0.0])
    unit.get_reflex_input_port().FixValue(context, r)
    np.testing.assert_allclose(
        unit.get_velocity_output_port().Eval(context) - v_0, r, atol=1e-12)
    # Unconnected reflex input counts as zero.
    context2 = unit.CreateDefaultContext()
    np.testing.assert_allclose(
        unit.get_velocity_output_port().Eval(context2), v_0, atol=1e-12)


def test_phase_feedback_moves_each_legs_oscillators():
    params = _KneeParams()
    unit = CpgUnit(params)
    context = unit.CreateDefaultContext()
    base = unit.EvalTimeDerivatives(context).CopyToVector()
    u = np.array([1.0, -2.0, 0.0, 0.5])
    unit.get_phase_feedback_input_port().FixValue(context, u)
    moved = unit.EvalTimeDerivatives(context).CopyToVector()
    np.testing.assert_allclose(moved[8:] - base[8:], u, atol=1e-12)
    np.testing.assert_allclose(moved[:8], base[:8], atol=1e-12)


def test_non_finite_reflex_is_rejected():
    unit = CpgUnit(_KneeParams(), "hip_pitch")
    context = unit.CreateDefaultContext()
    unit.get_reflex_input_port().FixValue(context, [0.0, np.nan, 0.0, 0.0])
    with pytest.raises(RuntimeError, match="hip_pitch.*non-finite reflex"):
        unit.CalcTimeDerivatives(context, unit.AllocateTimeDerivatives())


def test_new_signs_are_taken_in_at_their_event_with_theta_continuous():
    """Targets whose signs differ from the unit's (legs LF, RF flipped):
    the unit runs its own until its event at 0.3 s, then flips those
    legs' neuron deviations, x <- 2 cos ψ - x, with θ unchanged (a reflex
    holds the neurons off their cycle, so the deviation is not small)."""
    params = _KneeParams()
    flipped = -params.signs * np.array([1, 1, -1, -1])
    unit = CpgUnit(params, sign_change_times=[0.3])
    context = unit.CreateDefaultContext()
    unit.get_targets_input_port().FixValue(
        context, WithSigns(MakeTargets(params), flipped))
    unit.get_reflex_input_port().FixValue(context, [0.4, -0.3, 0.2, 0.1])
    # Before the event: exactly the unit with its own targets.
    same = CpgUnit(params)
    same_context = same.CreateDefaultContext()
    same.get_reflex_input_port().FixValue(same_context,
                                          [0.4, -0.3, 0.2, 0.1])
    simulator = Simulator(unit, context)
    simulator.AdvanceTo(0.3)
    same_context.SetTime(0.3)
    same_context.SetContinuousState(
        context.get_continuous_state_vector().CopyToVector())
    np.testing.assert_array_equal(
        unit.get_desired_state_output_port().Eval(context),
        same.get_desired_state_output_port().Eval(same_context))
    z = context.get_continuous_state_vector().CopyToVector()
    theta = unit.get_position_output_port().Eval(context)
    assert np.min(np.abs(z[:2] - np.cos(z[8:10]))) > 0.01
    simulator.AdvanceTo(0.3 + 1e-7)
    after = context.get_continuous_state_vector().CopyToVector()
    expected = z.copy()
    expected[:2] = 2.0 * np.cos(z[8:10]) - z[:2]
    np.testing.assert_allclose(after, expected, atol=1e-5)
    np.testing.assert_allclose(
        unit.get_position_output_port().Eval(context), theta, atol=1e-5)
    np.testing.assert_array_equal(context.get_discrete_state(0).get_value(),
                                  flipped)


def test_run_time_coefficient_change_is_continuous():
    params = _KneeParams()
    a2, b2 = params.a * 1.3, params.b.copy()
    a2[:, 0] = params.a[:, 0] - 0.2
    # The change at t = 1.3 s, scheduled in the targets vector.
    targets = Retarget(MakeTargets(params), 1.3, 0.5,
                       StackedCoefficients(a2, b2))
    unit = CpgUnit(params)
    diagram, sim, log, _ = _Simulate(unit, 4.0, targets)
    sim.AdvanceTo(4.0)
    data = log.FindLog(sim.get_context())
    t, theta = data.sample_times(), data.data()
    steps = np.abs(np.diff(theta, axis=1)).max()
    normal = np.abs(np.diff(theta[:, t < 1.3], axis=1)).max()
    assert steps < 1.5 * normal          # no jump at the change
    early = t < 1.25
    assert np.sqrt(np.mean((theta[:, early] -
                            _Pattern(params, t[early])) ** 2)) < 2e-3
    new = CpgParams(network=TROT, a=a2, b=b2, period=1.0)
    late = t > 2.5
    err = theta[:, late] - _Pattern(new, t[late])
    assert np.sqrt(np.mean(err ** 2)) < 3e-3


def test_run_time_gait_change_trot_to_walk():
    params = _KneeParams()
    targets = Retarget(MakeTargets(params), 2.0, 1.0,
                       phase_offsets=GetGait("walk").phase_offsets,
                       network=PackNetwork(WALK, 1.0))
    unit = CpgUnit(params)
    diagram, sim, log, _ = _Simulate(unit, 6.0, targets)
    sim.AdvanceTo(6.0)
    data = log.FindLog(sim.get_context())
    t, theta = data.sample_times(), data.data()
    normal = np.abs(np.diff(theta[:, t < 2.0], axis=1)).max()
    assert np.abs(np.diff(theta, axis=1)).max() < 1.5 * normal
    walk = CpgParams(network=WALK, a=params.a, b=params.b, period=1.0)
    late = t > 4.0
    err = theta[:, late] - _Pattern(walk, t[late])
    assert np.sqrt(np.mean(err ** 2)) < 3e-3


def test_period_change():
    params = _KneeParams()
    targets = Retarget(MakeTargets(params), 1.0, 1.0,
                       network=PackNetwork(TROT, 0.7))
    unit = CpgUnit(params)
    diagram, sim, log, _ = _Simulate(unit, 5.0, targets)
    sim.AdvanceTo(5.0)
    data = log.FindLog(sim.get_context())
    t, theta = data.sample_times(), data.data()
    late = t > 3.0
    spectrum = np.abs(np.fft.rfft(theta[0, late] - theta[0, late].mean()))
    freqs = np.fft.rfftfreq(late.sum(), t[1] - t[0])
    assert freqs[np.argmax(spectrum)] == pytest.approx(1 / 0.7, rel=0.1)


def test_retarget_starts_from_the_current_value_and_rate():
    """A retarget in the middle of a blend keeps the commands C¹: value and
    rate at the retarget time are those of the running blend."""
    params = _KneeParams()
    P1 = Retarget(MakeTargets(params), 0.2, 1.0,
                  StackedCoefficients(params.a * 1.4, params.b * 0.6))
    P2 = Retarget(P1, 0.5, 0.6, StackedCoefficients(params.a * 0.8,
                                                    params.b))
    z = np.concatenate([np.random.default_rng(1).normal(size=8),
                        [0.3, 1.1, -2.0, 4.0]])
    for t in (0.5, 0.5 + 1e-7):
        ref1 = EvaluateReference(P1, t, z, np.zeros(4))
        ref2 = EvaluateReference(P2, t, z, np.zeros(4))
        np.testing.assert_allclose(ref2, ref1, atol=2e-6)
    # A retarget to what already is the target keeps the running blend.
    same = Retarget(P2, 0.7, 0.3, StackedCoefficients(params.a * 0.8,
                                                      params.b))
    np.testing.assert_array_equal(same, P2)
    with pytest.raises(ValueError, match="duration"):
        Retarget(P2, 0.7, -1.0, StackedCoefficients(params.a, params.b))
    with pytest.raises(ValueError, match="coefficients needs"):
        Retarget(P2, 0.7, 1.0, np.zeros(3))


def test_phase_offsets_are_retargeted_the_shortest_way():
    params = _KneeParams()
    # Trot (0, .5, .5, 0) to offsets (0.9, .5, .5, 0): LF goes -0.1, not +0.9.
    P = Retarget(MakeTargets(params), 0.0, 1.0,
                 phase_offsets=(0.9, 0.5, 0.5, 0.0))
    from cpg_drake.cpg.kernel import BlendEnd, TargetsLayout
    end = BlendEnd(P, TargetsLayout(P).offsets)
    np.testing.assert_allclose(end, [-0.1, 0.5, 0.5, 0.0])


def test_bad_params():
    with pytest.raises(ValueError, match="shape"):
        CpgParams(network=TROT, a=np.zeros((3, 7)), b=np.zeros((3, 7)),
                  period=1.0)
    with pytest.raises(ValueError, match="period"):
        CpgParams(network=TROT, a=np.zeros((4, 7)), b=np.zeros((4, 7)),
                  period=0.0)
    with pytest.raises(ValueError, match="finite"):
        CpgParams(network=TROT, a=np.full((4, 7), np.inf),
                  b=np.zeros((4, 7)), period=1.0)


def test_desired_state_is_position_then_velocity():
    unit = CpgUnit(_KneeParams())
    context = unit.CreateDefaultContext()
    context.SetTime(0.37)
    unit.get_reflex_input_port().FixValue(context, [0.3, 0.0, -0.2, 0.1])
    np.testing.assert_array_equal(
        unit.get_desired_state_output_port().Eval(context),
        np.concatenate([unit.get_position_output_port().Eval(context),
                        unit.get_velocity_output_port().Eval(context)]))


@pytest.mark.parametrize("t", [0.0, 0.25, 0.5, 0.9, 1.2, 2.0])
def test_compiled_kernel_matches_the_numpy_oracle(t):
    """The compiled evaluation equals the test's numpy oracle, steady and
    inside coefficient, offset and network blends (with a start rate: a
    retarget in the middle of a blend)."""
    params = _KneeParams()
    rng = np.random.default_rng(7)
    P = Retarget(MakeTargets(params), 0.2, 1.0,
                 StackedCoefficients(params.a * 1.4, params.b * 0.6))
    P = Retarget(P, 0.5, 0.6, StackedCoefficients(params.a * 0.8, params.b))
    P = Retarget(P, 0.5, 0.8, phase_offsets=GetGait("walk").phase_offsets,
                 network=PackNetwork(WALK, 1.0))
    for _ in range(5):
        z = np.concatenate([rng.normal(size=8), rng.uniform(-7, 7, 4)])
        reflex = rng.normal(size=4)
        rates, command = np.zeros(12), np.zeros(8)
        phase = rng.normal(size=4)
        assert EvaluateCpgUnit(t, z, reflex, phase, P, rates, command)
        reference = EvaluateReference(P, t, z, reflex, phase)
        np.testing.assert_allclose(np.concatenate([rates, command]),
                                   reference, rtol=1e-12, atol=1e-12)
