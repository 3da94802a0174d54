"""The perturbation experiment of §II-C (Fig. 3) on a CpgUnit diagram.

The paper puts four signals into the RNN neurons, in rad/s: an impact of
about 2000 into neuron 1 at t = 2 s, a constant -20 into neuron 2, a ramp of
40 /s into neuron 3 and 20 exp(sin(2πt/T)) into neuron 4, from t = 1 s to
2 s. We read "p rad/s into neuron i" as a rate of the neuron state,
ẋ_i += p, and apply it through the unit's ``reflex`` port as r_i = κ_i p
(see ``cpg_drake.cpg.unit``). The impact is a rectangular pulse of
``impact_width_s`` (1 ms by default, one plant step: Δx_1 ≈ 2).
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


def MakePerturbationDiagram(params: CpgParams, case: str | None,
                            config: PerturbationConfig):
    """A CpgUnit driven by the §II-C inputs; returns (diagram, unit, logs)."""
    builder = DiagramBuilder()
    unit = builder.AddNamedSystem("cpg_unit", CpgUnit(params, "knee"))
    dt = config.sample_dt
    breaks = np.arange(0.0, config.duration_s + 2 * dt, dt)
    if case is None:
        samples = np.zeros((NUM_LEGS, breaks.size))
    else:
        samples = NeuronInputs(case, config, params.period, breaks)
    source = builder.AddNamedSystem(
        "neuron_input", TrajectorySource(
            PiecewisePolynomial.ZeroOrderHold(breaks, samples)))
    kappa = NeuronGains(params.a[:, 1], params.reflex_gain_floor)
    to_reflex = builder.AddNamedSystem("neuron_to_joint_rate",
                                       MatrixGain(np.diag(kappa)))
    builder.Connect(source.get_output_port(), to_reflex.get_input_port())
    builder.Connect(to_reflex.get_output_port(),
                    unit.get_reflex_input_port())
    if config.phase_coupling_per_s > 0 or case == PHASE_CASE:
        _AddPhaseFeedback(builder, unit, params, case, config, breaks)
    logs = {
        "position": LogVectorOutput(unit.get_position_output_port(),
                                    builder, dt),
        "neurons": LogVectorOutput(unit.get_neurons_output_port(), builder,
                                   dt),
        "input": LogVectorOutput(source.get_output_port(), builder, dt),
        "phase": LogVectorOutput(unit.get_phase_output_port(), builder, dt),
    }
    diagram = builder.Build()
    diagram.set_name("cpg_perturbation")
    return diagram, unit, logs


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


def _Run(params, case, config):
    diagram, unit, logs = MakePerturbationDiagram(params, case, config)
    simulator = Simulator(diagram)
    # The pulses are step inputs: keep the integrator from stepping over
    # them by bounding the step to the input's sample time.
    simulator.get_mutable_integrator().set_maximum_step_size(
        config.sample_dt)
    simulator.AdvanceTo(config.duration_s)
    context = simulator.get_context()
    pos = logs["position"].FindLog(context)
    return (pos.sample_times(), pos.data(),
            logs["neurons"].FindLog(context).data(),
            logs["input"].FindLog(context).data(),
            logs["phase"].FindLog(context).data())


def GaitPhaseError(phase, offsets) -> np.ndarray:
    """max_i |wrap(2π (φ_i - f_i) - common)| over time (rad): how far the
    legs' phases (fractions, (4, n)) are from the gait's relations."""
    from cpg_drake.cpg.phase_coupling import WrapPi
    rel = 2 * np.pi * (np.asarray(phase) -
                       np.asarray(offsets, dtype=float)[:, None])
    common = np.arctan2(np.mean(np.sin(rel), axis=0),
                        np.mean(np.cos(rel), axis=0))
    return np.max(np.abs(WrapPi(rel - common)), axis=0)


def RunPerturbationExperiment(params: CpgParams,
                              config: PerturbationConfig | None = None,
                              cases=CASES):
    """Runs the unperturbed unit and the cases (default the paper's five;
    add ``PHASE_CASE`` for the oscillator phase kick); returns metrics,
    runs."""
    config = config or PerturbationConfig()
    T = params.period
    t, ref, ref_x, _, _ = _Run(params, None, config)
    pattern = np.array([
        FourierSeries(params.a[i], params.b[i], T).Evaluate(
            t, params.phase_offsets[i] * T) for i in range(NUM_LEGS)])
    before = t < config.window_s[0]
    steady_rmse = float(np.sqrt(np.mean((ref[:, before] -
                                         pattern[:, before]) ** 2)))
    ptp = float(np.max(np.ptp(ref[:, t >= T], axis=1)))
    tol = config.tolerance_fraction * ptp
    runs = {"unperturbed": (t, ref, ref_x, None), "pattern": pattern}
    results = []
    for case in cases:
        tc, y, x, u, phase = _Run(params, case, config)
        end = InputEnd(case, config)
        if case == PHASE_CASE:
            # A phase kick may shift the whole gait in time, which is as
            # good a cycle: judge the gait's phase relations instead, in
            # the same fraction of a cycle as the outputs.
            err = GaitPhaseError(phase, params.phase_offsets)
            tol_case = 2 * np.pi * config.tolerance_fraction
        else:
            err = np.max(np.abs(y - ref), axis=0)
            tol_case = tol
        outside = np.flatnonzero((err > tol_case) & (tc >= end))
        if outside.size == 0:
            recovery = 0.0
        else:
            recovery = float(tc[outside[-1]] + config.sample_dt - end)
        recovered = bool(outside.size == 0 or
                         tc[outside[-1]] < tc[-1] - 2 * T)
        max_rate = float(np.max(np.abs(np.diff(y, axis=1))) /
                         config.sample_dt)
        results.append({
            "name": case,
            "input_end_s": end,
            "recovery_time_s": recovery,
            "recovery_periods": recovery / T,
            "recovered": recovered,
            "max_deviation_rad": float(np.max(np.abs(y - ref))),
            "max_output_rate_rad_s": max_rate,
        })
        runs[case] = (tc, y, x, u)
    metrics = {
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
        "all_recovered": all(c["recovered"] for c in results),
        "unperturbed_max_output_rate_rad_s": float(
            np.max(np.abs(np.diff(ref, axis=1))) / config.sample_dt),
    }
    return metrics, runs
