"""The perturbation experiment of §II-C (Fig. 3) on a CpgUnit diagram.

The paper puts four signals into the RNN neurons, in rad/s: an impact of
about 2000 into neuron 1 at t = 2 s, a constant -20 into neuron 2, a ramp of
40 /s into neuron 3 and 20 exp(sin(2πt/T)) into neuron 4, from t = 1 s to
2 s. We read "p rad/s into neuron i" as a rate of the neuron state,
ẋ_i += p, and apply it through the unit's ``reflex`` port as r_i = κ_i p
(see ``cpg_drake.cpg.unit``). The impact is a rectangular pulse of
``impact_width_s`` (1 ms by default, one plant step: Δx_1 ≈ 2).

The same kicks drive the Hopf CPG (``model="hopf"``, ``cpg_drake.cpg.hopf``)
through its ``oscillator_input``: p into neuron i is p into oscillator i's
Cartesian coordinate X_i = r_i cos ψ_i, the coordinate neuron i holds on
its cycle (x_i = cos φ_1i), so Ẋ_i += p: ṙ_i += p cos ψ_i, ψ̇_i += -p sin
ψ_i / r_i. Its four oscillators drive the four knees (the App. B patterns,
β = 0.5 since the paper gives no duty factor for them).

Recovery is measured twice: to the unperturbed output (the paper's
measure), and to the cycle, against the unperturbed output shifted by the
common phase shift the kicks left (the circular mean of the legs' phase
changes at the end). The paper's units keep their phase (the linear
oscillators are a clock the Eq. 5 regulation ties the network to), so both
are the same for them; a Hopf network has no clock, and a kick may leave a
lasting common phase shift, harmless to a gait.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (LogVectorOutput, MatrixGain,
                                        TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from cpg_drake.cpg.params import CpgParams, NeuronGains
from cpg_drake.cpg.unit import CpgUnit
from cpg_drake.cpg.fourier import FourierSeries
from cpg_drake.cpg.gaits import NUM_LEGS
from cpg_drake.cpg.hopf import HopfCpg, HopfParams, ReflexRate

MODELS = ("tran2009", "hopf")
# The knee's rows in the Hopf system's 16 positions ([joint type, leg]).
_HOPF_KNEE = slice(2 * NUM_LEGS, 3 * NUM_LEGS)


@dataclasses.dataclass
class PerturbationConfig:
    """The §II-C inputs (neuron-state rates, rad/s) and their timing."""

    impact: float = 2000.0
    impact_time_s: float = 2.0
    impact_width_s: float = 0.001
    constant: float = -20.0
    ramp_rate: float = 40.0
    periodic_gain: float = 20.0
    window_s: tuple = (1.0, 2.0)
    duration_s: float = 6.0
    sample_dt: float = 0.001
    tolerance_fraction: float = 0.02
    # Beyond the paper: the inter-leg phase coupling of the contact-driven
    # phase (cpg_drake.cpg.phase_coupling; 0: the paper's CPG), and a kick
    # of leg 1's oscillator phase by this fraction of a period (a 10 ms
    # pulse at impact_time_s), run as the extra case "phase".
    phase_coupling_per_s: float = 0.0
    phase_kick: float = 0.25
    phase_kick_width_s: float = 0.01


CASES = ("impact", "constant", "ramp", "periodic", "all")
PHASE_CASE = "phase"


def NeuronInputs(case: str, config: PerturbationConfig, period: float,
                 t: np.ndarray) -> np.ndarray:
    """The input into neurons 1..4 (rad/s, ẋ units) at times t, (4, len(t))."""
    if case not in CASES + (PHASE_CASE,):
        raise ValueError(f"Unknown perturbation case {case!r}; use one of "
                         f"{CASES + (PHASE_CASE,)}")
    u = np.zeros((NUM_LEGS, t.size))
    t0, t1 = config.window_s
    inside = (t >= t0) & (t < t1)
    if case in ("impact", "all"):
        ti = config.impact_time_s
        u[0] = np.where((t >= ti) & (t < ti + config.impact_width_s),
                        config.impact, 0.0)
    if case in ("constant", "all"):
        u[1] = np.where(inside, config.constant, 0.0)
    if case in ("ramp", "all"):
        u[2] = np.where(inside, config.ramp_rate * (t - t0), 0.0)
    if case in ("periodic", "all"):
        u[3] = np.where(inside, config.periodic_gain *
                        np.exp(np.sin(2.0 * np.pi * t / period)), 0.0)
    return u


def InputEnd(case: str, config: PerturbationConfig) -> float:
    """When the last input of a case stops."""
    end = config.window_s[1]
    if case == "impact":
        return config.impact_time_s + config.impact_width_s
    if case == PHASE_CASE:
        return config.impact_time_s + config.phase_kick_width_s
    if case == "all":
        return max(end, config.impact_time_s + config.impact_width_s)
    return end


def DefaultHopfParams(params: CpgParams) -> HopfParams:
    """The Hopf CPG of the experiment: β = 0.5, λ of the unit, the other
    parameters at their defaults."""
    return HopfParams(duty_factor=0.5, reflex_rate_per_s=ReflexRate(params))


def MakePerturbationDiagram(params: CpgParams, case: str | None,
                            config: PerturbationConfig,
                            model: str = "tran2009",
                            hopf_params: HopfParams | None = None):
    """A CpgUnit (or, ``model="hopf"``, a HopfCpg whose knees run
    ``params``) driven by the §II-C inputs; returns (diagram, system,
    logs)."""
    if model not in MODELS:
        raise ValueError(f"Unknown CPG model {model!r}; use one of {MODELS}")
    builder = DiagramBuilder()
    dt = config.sample_dt
    breaks = np.arange(0.0, config.duration_s + 2 * dt, dt)
    if case is None:
        samples = np.zeros((NUM_LEGS, breaks.size))
    else:
        samples = NeuronInputs(case, config, params.period, breaks)
    source = builder.AddNamedSystem(
        "neuron_input", TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(breaks, samples)))
    if model == "hopf":
        system = builder.AddNamedSystem("hopf_cpg", HopfCpg(
            [params] * 4, hopf_params or DefaultHopfParams(params)))
        builder.Connect(source.get_output_port(),
                        system.get_oscillator_input_port())
        logs = {
            "position": LogVectorOutput(system.get_position_output_port(),
                                        builder, dt),
            "neurons": LogVectorOutput(system.get_cpg_state_output_port(),
                                       builder, dt),
        }
    else:
        system = builder.AddNamedSystem("cpg_unit", CpgUnit(params, "knee"))
        kappa = NeuronGains(params.a[:, 1], params.reflex_gain_floor)
        to_reflex = builder.AddNamedSystem("neuron_to_joint_rate",
                                           MatrixGain(np.diag(kappa)))
        builder.Connect(source.get_output_port(), to_reflex.get_input_port())
        builder.Connect(to_reflex.get_output_port(),
                        system.get_reflex_input_port())
        if config.phase_coupling_per_s > 0 or case == PHASE_CASE:
            _AddPhaseFeedback(builder, system, params, case, config, breaks)
        logs = {
            "position": LogVectorOutput(system.get_position_output_port(),
                                        builder, dt),
            "neurons": LogVectorOutput(system.get_neurons_output_port(),
                                       builder, dt),
        }
    logs["phase"] = LogVectorOutput(system.get_phase_output_port(), builder,
                                    dt)
    logs["input"] = LogVectorOutput(source.get_output_port(), builder, dt)
    diagram = builder.Build()
    diagram.set_name("cpg_perturbation")
    return diagram, system, logs


def _AddPhaseFeedback(builder, unit, params, case, config, breaks):
    """The coupling (if on) plus the phase kick (case "phase") into the
    unit's phase_feedback."""
    from pydrake.systems.primitives import Adder
    from cpg_drake.cpg.phase_coupling import LegPhaseCoupling
    kick = np.zeros((NUM_LEGS, breaks.size))
    if case == PHASE_CASE:
        t0 = config.impact_time_s
        on = (breaks >= t0) & (breaks < t0 + config.phase_kick_width_s)
        kick[0, on] = 2 * np.pi * config.phase_kick / config.phase_kick_width_s
    source = builder.AddNamedSystem("phase_kick", TrajectorySource(
        PiecewisePolynomial.ZeroOrderHold(breaks, kick)))
    total = builder.AddNamedSystem("phase_feedback", Adder(2, NUM_LEGS))
    coupling = builder.AddNamedSystem("phase_coupling", LegPhaseCoupling(
        params.phase_offsets, config.phase_coupling_per_s))
    builder.Connect(unit.get_phase_output_port(),
                    coupling.get_input_port())
    builder.Connect(coupling.get_output_port(), total.get_input_port(0))
    builder.Connect(source.get_output_port(), total.get_input_port(1))
    builder.Connect(total.get_output_port(),
                    unit.get_phase_feedback_input_port())


def _Run(params, case, config, model="tran2009", hopf_params=None):
    diagram, unit, logs = MakePerturbationDiagram(params, case, config,
                                                  model, hopf_params)
    simulator = Simulator(diagram)
    # The pulses are step inputs: keep the integrator from stepping over
    # them by bounding the step to the input's sample time.
    simulator.get_mutable_integrator().set_maximum_step_size(
        config.sample_dt)
    simulator.AdvanceTo(config.duration_s)
    context = simulator.get_context()
    pos = logs["position"].FindLog(context)
    y = pos.data()
    if model == "hopf":
        y = y[_HOPF_KNEE]
    return (pos.sample_times(), y,
            logs["neurons"].FindLog(context).data(),
            logs["input"].FindLog(context).data(),
            logs["phase"].FindLog(context).data())


def _RecoveryTime(t, y, ref, tol, end, sample_dt):
    """Time from ``end`` until |y - ref| stays within ``tol`` (every
    output), and whether it does so 2 periods before the end of the log
    (``_recovered``, needs the period: see the caller)."""
    err = np.max(np.abs(y - ref), axis=0)
    outside = np.flatnonzero((err > tol) & (t >= end))
    if outside.size == 0:
        return 0.0, None
    return float(t[outside[-1]] + sample_dt - end), float(t[outside[-1]])


def GaitPhaseError(phase, offsets) -> np.ndarray:
    """max_i |wrap(2π (φ_i - f_i) - common)| over time (rad): how far the
    legs' phases (fractions, (4, n)) are from the gait's relations."""
    from cpg_drake.cpg.phase_coupling import CommonPhase, WrapPi
    rel = 2 * np.pi * (np.asarray(phase) -
                       np.asarray(offsets, dtype=float)[:, None])
    return np.max(np.abs(WrapPi(rel - CommonPhase(rel))), axis=0)


def ShiftedReference(t, ref, shift_s, period):
    """The unperturbed (periodic) output shifted in time: ref(t + shift),
    wrapped back by one period where t + shift leaves the log."""
    ts = np.asarray(t) + shift_s
    ts = np.where(ts > t[-1], ts - period, ts)
    ts = np.where(ts < t[0], ts + period, ts)
    return np.array([np.interp(ts, t, row) for row in ref])


def RunPerturbationExperiment(params: CpgParams,
                              config: PerturbationConfig | None = None,
                              model: str = "tran2009",
                              hopf_params: HopfParams | None = None,
                              cases=CASES):
    """Runs the unperturbed system and the cases (default the paper's
    five; add ``PHASE_CASE`` for a kick of leg 1's oscillator phase);
    returns metrics, runs.

    Args:
        model: "tran2009" (a CpgUnit) or "hopf" (a HopfCpg, see the module).
        hopf_params: The Hopf CPG's parameters (default
            ``DefaultHopfParams``).
    """
    config = config or PerturbationConfig()
    T = params.period
    t, ref, ref_x, _, ref_phase = _Run(params, None, config, model,
                                       hopf_params)
    pattern = np.array([
        FourierSeries(params.a[i], params.b[i], T).Evaluate(
            t, params.phase_offsets[i] * T) for i in range(NUM_LEGS)])
    before = t < config.window_s[0]
    steady_rmse = float(np.sqrt(np.mean((ref[:, before] -
                                         pattern[:, before]) ** 2)))
    ptp = float(np.max(np.ptp(ref[:, t >= T], axis=1)))
    tol = config.tolerance_fraction * ptp
    runs = {"unperturbed": (t, ref, ref_x, None), "pattern": pattern,
            "model": model}
    results = []
    for case in cases:
        if case == PHASE_CASE and model != "tran2009":
            raise ValueError("the phase case kicks a CpgUnit's oscillator")
        tc, y, x, u, phase = _Run(params, case, config, model, hopf_params)
        end = InputEnd(case, config)
        if case == PHASE_CASE:
            # A phase kick may shift the whole gait in time, which is as
            # good a cycle: judge the gait's phase relations instead, in
            # the same fraction of a cycle as the outputs.
            err = GaitPhaseError(phase, params.phase_offsets)
            outside = np.flatnonzero(
                (err > 2 * np.pi * config.tolerance_fraction) & (tc >= end))
            recovery, last = ((0.0, None) if outside.size == 0 else
                              (float(tc[outside[-1]] + config.sample_dt -
                                     end), float(tc[outside[-1]])))
        else:
            recovery, last = _RecoveryTime(tc, y, ref, tol, end,
                                           config.sample_dt)
        recovered = bool(last is None or last < tc[-1] - 2 * T)
        # The common phase shift the kicks left (cycles): the circular
        # mean over the legs at the end.
        change = 2 * np.pi * (phase[:, -1] - ref_phase[:, -1])
        shift = float(np.arctan2(np.mean(np.sin(change)),
                                 np.mean(np.cos(change))) / (2 * np.pi))
        shifted = ShiftedReference(t, ref, shift * T, T)
        cycle_recovery, cycle_last = _RecoveryTime(tc, y, shifted, tol, end,
                                                   config.sample_dt)
        max_rate = float(np.max(np.abs(np.diff(y, axis=1))) /
                         config.sample_dt)
        results.append({
            "name": case,
            "input_end_s": end,
            "recovery_time_s": recovery,
            "recovery_periods": recovery / T,
            "recovered": recovered,
            "phase_shift_cycles": shift,
            "cycle_recovery_time_s": cycle_recovery,
            "cycle_recovery_periods": cycle_recovery / T,
            "cycle_recovered": bool(cycle_last is None or
                                    cycle_last < tc[-1] - 2 * T),
            "max_deviation_rad": float(np.max(np.abs(y - ref))),
            "max_output_rate_rad_s": max_rate,
        })
        runs[case] = (tc, y, x, u)
    metrics = {
        "model": model,
        "period_s": T,
        "tolerance_rad": tol,
        "tolerance_fraction_of_peak_to_peak": config.tolerance_fraction,
        "impact_width_s": config.impact_width_s,
        "regulation_gain": params.regulation_gain,
        "network_gait": params.network.gait,
        "steady_state_rmse_rad": steady_rmse,
        "phase_coupling_per_s": config.phase_coupling_per_s,
        "cases": results,
        "max_recovery_periods": max(c["recovery_periods"] for c in results),
        "max_cycle_recovery_periods": max(c["cycle_recovery_periods"]
                                          for c in results),
        "all_recovered": all(c["recovered"] for c in results),
        "all_cycle_recovered": all(c["cycle_recovered"] for c in results),
        "unperturbed_max_output_rate_rad_s": float(
            np.max(np.abs(np.diff(ref, axis=1))) / config.sample_dt),
    }
    if model == "hopf":
        hp = hopf_params or DefaultHopfParams(params)
        metrics["hopf"] = {"duty_factor": hp.duty_factor,
                           "coupling": hp.coupling,
                           "convergence": hp.convergence, "mu": hp.mu}
    return metrics, runs
