"""PrimitivesCpgUnit against the Python CpgUnit: ports, equivalence at random
states/inputs/parameters, run-time changes, short simulations, continuity."""

import dataclasses

import numpy as np
import pytest
from pydrake.systems.analysis import (ApplySimulatorConfig, Simulator,
                                      SimulatorConfig)
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, LogVectorOutput,
                                        Sine)

from cpg_drake.cpg.unit import CpgParams, CpgUnit
from cpg_drake.cpg.unit_primitives import PrimitivesCpgUnit, MakePrimitivesCpgUnit
from cpg_drake.cpg.gaits import GetGait
from cpg_drake.cpg.construction import ConstructNetwork
from cpg_drake.cpg.network import AppendixBPreset
from cpg_drake.cpg.shipped_networks import LoadGaitNetwork

TROT = LoadGaitNetwork("trot")
WALK = LoadGaitNetwork("walk")
TROT_C = ConstructNetwork("trot", 1.0)


def _KneeParams(**kwargs):
    a, b = AppendixBPreset().KneeCoefficients()
    kwargs.setdefault("reflex_gain_floor", 0.05)
    kwargs.setdefault("network", TROT)
    kwargs.setdefault("period", 0.5)
    return CpgParams(a=a, b=b, **kwargs)


def _RandomParams(rng, num_harmonics=6):
    a = 0.3 * rng.normal(size=(4, num_harmonics + 1))
    b = 0.3 * rng.normal(size=(4, num_harmonics + 1))
    a[:, 1] = rng.choice([-1, 1], 4) * rng.uniform(0.02, 0.5, 4)
    return CpgParams(network=rng.choice([TROT, WALK, TROT_C]), a=a, b=b,
                     period=rng.uniform(0.4, 1.2),
                     phase_offsets=tuple(rng.uniform(0, 1, 4)),
                     regulation_gain=rng.uniform(0.5, 3.0),
                     reflex_gain_floor=rng.uniform(0.05, 0.3))


def _Compare(ref, fast, cr, cf, z, r, t):
    for c, unit in ((cr, ref), (cf, fast)):
        c.SetTime(t)
        c.SetContinuousState(z)
        unit.get_reflex_input_port().FixValue(c, r)
    outs = [np.max(np.abs(ref.get_output_port(k).Eval(cr) -
                          fast.get_output_port(k).Eval(cf)))
            for k in range(4)]
    deriv = np.max(np.abs(ref.EvalTimeDerivatives(cr).CopyToVector() -
                          fast.EvalTimeDerivatives(cf).CopyToVector()))
    return max(outs), deriv


def test_ports_and_default_context():
    params = _KneeParams()
    unit = MakePrimitivesCpgUnit(params, "knee")
    assert isinstance(unit, PrimitivesCpgUnit)
    assert unit.get_name() == "knee"
    assert unit.num_input_ports() == 1
    assert unit.get_reflex_input_port().get_name() == "reflex"
    assert unit.get_reflex_input_port().size() == 4
    names = [unit.get_output_port(i).get_name()
             for i in range(unit.num_output_ports())]
    assert names == ["position", "velocity", "neurons", "phase",
                     "desired_state"]
    sizes = [unit.get_output_port(i).size()
             for i in range(unit.num_output_ports())]
    assert sizes == [4, 4, 8, 4, 8]
    assert unit.num_harmonics == 6
    context = unit.CreateDefaultContext()
    assert context.num_continuous_states() == 12     # [x; ψ], as CpgUnit
    ref = CpgUnit(params)
    cr = ref.CreateDefaultContext()
    for c, u in ((cr, ref), (context, unit)):
        u.get_reflex_input_port().FixValue(c, np.zeros(4))
    np.testing.assert_allclose(
        context.get_continuous_state_vector().CopyToVector(),
        cr.get_continuous_state_vector().CopyToVector(), atol=1e-15)
    for k in range(4):
        np.testing.assert_allclose(unit.get_output_port(k).Eval(context),
                                   ref.get_output_port(k).Eval(cr),
                                   atol=1e-12)
    np.testing.assert_allclose(unit.get_phase_output_port().Eval(context),
                               [0.0, 0.5, 0.5, 0.0], atol=1e-15)
    assert unit.ReflexTimeConstant() == pytest.approx(
        ref.ReflexTimeConstant(), rel=1e-15)


def test_matches_cpg_unit_at_random_states_inputs_and_params():
    rng = np.random.default_rng(7)
    worst = 0.0
    for trial in range(12):
        params = _RandomParams(rng, num_harmonics=6 if trial % 3 else 3)
        ref, fast = CpgUnit(params), MakePrimitivesCpgUnit(params)
        cr, cf = ref.CreateDefaultContext(), fast.CreateDefaultContext()
        for _ in range(3):
            z = np.concatenate([rng.normal(size=8),
                                rng.uniform(-50, 50, size=4)])
            r = rng.normal(size=4)
            out, deriv = _Compare(ref, fast, cr, cf, z, r,
                                  rng.uniform(0, 100))
            worst = max(worst, out, deriv)
    assert worst < 1e-9


def _Changes(unit, context, rng_seed=3):
    """A coefficient change, a period and gait change trot -> walk, then
    heading-controller-like retargets every 0.1 s (0.2 s transitions)."""
    params = unit.get_params(context)
    a, b = params.a, params.b
    context.SetTime(0.5)
    unit.SetFourierCoefficients(context, 1.3 * a, 0.7 * b, 0.5)
    context.SetTime(1.0)
    unit.SetPeriod(context, 0.6, 1.0)
    unit.SetGait(context, GetGait("walk"), network=WALK, transition_s=1.0)
    rng = np.random.default_rng(rng_seed)
    for k in range(8):
        context.SetTime(1.3 + 0.1 * k)
        unit.SetFourierCoefficients(context, a * (1 + 0.05 * rng.normal()),
                                    b, 0.2)


@pytest.mark.parametrize("floor", [0.3, 0.05])
def test_matches_cpg_unit_through_run_time_changes(floor):
    # floor 0.3 keeps every κ at the floor (as the walking k-library does):
    # exact with reflexes. With floor 0.05 the knee's κ follows a_1, and the
    # reflex gain 1/κ is blended linearly (the one approximation): exact
    # without reflex, small with it.
    params = _KneeParams(reflex_gain_floor=floor)
    ref, fast = CpgUnit(params), MakePrimitivesCpgUnit(params)
    cr, cf = ref.CreateDefaultContext(), fast.CreateDefaultContext()
    _Changes(ref, cr)
    _Changes(fast, cf)
    assert fast.get_params(cf).period == ref.get_params(cr).period
    np.testing.assert_array_equal(fast.get_params(cf).a,
                                  ref.get_params(cr).a)
    assert fast.get_params(cf).network is WALK
    rng = np.random.default_rng(5)
    for t in np.linspace(0.4, 3.0, 27):
        z = np.concatenate([rng.normal(size=8), rng.uniform(-9, 9, 4)])
        out, deriv = _Compare(ref, fast, cr, cf, z, np.zeros(4), t)
        assert max(out, deriv) < 1e-9, t
        out, deriv = _Compare(ref, fast, cr, cf, z, rng.normal(size=4), t)
        assert out < 1e-9, t
        assert deriv < (1e-9 if floor == 0.3 else 0.5), t


def _Simulate(unit, duration=3.0, reflex=True):
    builder = DiagramBuilder()
    builder.AddSystem(unit)
    if reflex:
        src = builder.AddSystem(Sine(0.3 * np.ones(4), 7.0 * np.ones(4),
                                     np.arange(4.0), True))
        builder.Connect(src.get_output_port(0), unit.get_reflex_input_port())
    else:
        src = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
        builder.Connect(src.get_output_port(), unit.get_reflex_input_port())
    pos = LogVectorOutput(unit.get_position_output_port(), builder, 1e-3)
    vel = LogVectorOutput(unit.get_velocity_output_port(), builder, 1e-3)
    simulator = Simulator(builder.Build())
    ApplySimulatorConfig(SimulatorConfig(
        integration_scheme="explicit_euler", max_step_size=1e-3,
        use_error_control=False), simulator)
    root = simulator.get_mutable_context()
    context = unit.GetMyMutableContextFromRoot(root)
    unit.SetInitialState(context)
    params = unit.get_params(context)
    a, b = params.a, params.b
    rng = np.random.default_rng(0)
    simulator.AdvanceTo(0.5)
    unit.SetFourierCoefficients(context, 1.3 * a, b, 0.5)
    simulator.AdvanceTo(1.0)
    unit.SetPeriod(context, 0.6, 1.0)
    unit.SetGait(context, GetGait("walk"), network=WALK, transition_s=1.0)
    for k in range(8):
        simulator.AdvanceTo(1.3 + 0.1 * k)
        unit.SetFourierCoefficients(context, a * (1 + 0.05 * rng.normal()),
                                    b, 0.2)
    simulator.AdvanceTo(duration)
    log_p, log_v = pos.FindLog(root), vel.FindLog(root)
    return log_p.sample_times(), log_p.data(), log_v.data()


def test_short_simulation_matches_cpg_unit_and_stays_continuous():
    params = _KneeParams()
    for reflex, tol_p, tol_v in ((True, 1e-3, 2e-2), (False, 1e-9, 1e-8)):
        t, pr, vr = _Simulate(CpgUnit(params), reflex=reflex)
        _, pf, vf = _Simulate(MakePrimitivesCpgUnit(params), reflex=reflex)
        assert np.max(np.abs(pf - pr)) < tol_p
        assert np.max(np.abs(vf - vr)) < tol_v
    # Continuity: every 1 ms step of θ is accounted for by the commanded
    # rate θ̇ (a jump would not be), and θ̇ is the derivative of θ through all
    # the changes.
    steps = np.abs(np.diff(pf, axis=1))
    assert steps.max() < 1.1 * np.abs(vf).max() * 1e-3
    fd = np.gradient(pf, t, axis=1)
    assert np.max(np.abs(fd - vf)[:, 2:-2]) < 0.05 * np.abs(vf).max()


def test_api_matches_cpg_unit():
    params = _KneeParams()
    ref, fast = CpgUnit(params), MakePrimitivesCpgUnit(params)
    cr, cf = ref.CreateDefaultContext(), fast.CreateDefaultContext()
    for u, c in ((ref, cr), (fast, cf)):
        c.SetTime(0.7)
        u.SetGait(c, (0.0, 0.25, 0.5, 0.75), transition_s=0.3)
        u.SetInitialState(c)
    np.testing.assert_allclose(
        cf.get_continuous_state_vector().CopyToVector(),
        cr.get_continuous_state_vector().CopyToVector(), atol=1e-12)
    np.testing.assert_allclose(fast.OscillatorPhases(cf),
                               ref.OscillatorPhases(cr))
    assert fast.get_params(cf).phase_offsets == (0.0, 0.25, 0.5, 0.75)
    new = dataclasses.replace(params, period=0.8, regulation_gain=1.0)
    for u, c in ((ref, cr), (fast, cf)):
        u.SetParams(c, new)
    assert fast.ReflexTimeConstant(cf) == pytest.approx(
        ref.ReflexTimeConstant(cr), rel=1e-15)
    z = cr.get_continuous_state_vector().CopyToVector()
    out, deriv = _Compare(ref, fast, cr, cf, z, np.ones(4), 0.9)
    assert max(out, deriv) < 1e-9
    bad = _KneeParams()
    bad = CpgParams(network=TROT, a=bad.a[:, :4], b=bad.b[:, :4], period=1.0)
    with pytest.raises(ValueError, match="harmonics"):
        fast.SetParams(cf, bad)
    with pytest.raises(ValueError, match="transition_s"):
        fast.SetPeriod(cf, 0.7, -1.0)


def test_context_made_by_a_parent_diagram():
    # Drake's own contexts hold the primitives' defaults (zero MLP weights,
    # NaN clock parameters): the outputs are NaN until the unit writes them.
    params = _KneeParams()
    builder = DiagramBuilder()
    unit = builder.AddSystem(MakePrimitivesCpgUnit(params))
    zero = builder.AddSystem(ConstantVectorSource(np.zeros(4)))
    builder.Connect(zero.get_output_port(), unit.get_reflex_input_port())
    diagram = builder.Build()
    root = diagram.CreateDefaultContext()
    context = unit.GetMyMutableContextFromRoot(root)
    assert not unit.IsInitialized(context)
    assert np.all(np.isnan(unit.get_position_output_port().Eval(context)))
    unit.SetInitialState(context)
    assert unit.IsInitialized(context)
    ref = CpgUnit(params)
    cr = ref.CreateDefaultContext()
    ref.get_reflex_input_port().FixValue(cr, np.zeros(4))
    np.testing.assert_allclose(unit.get_position_output_port().Eval(context),
                               ref.get_position_output_port().Eval(cr),
                               atol=1e-12)
