"""Numerical evidence for the limit cycle of the Eq. 3 network.

The paper (§II-B) says that proving the existence and stability of the cycle
in eight dimensions is hard. Here we measure it: ``MeasureLimitCycle`` finds
the free-running cycle and its period, amplitudes and phase lags;
``FloquetMultipliers`` integrates the variational equation
Φ̇ = (∂f/∂x) Φ over one period of the cycle and returns the eigenvalues of the
monodromy matrix Φ(T). An autonomous cycle always has one multiplier at 1
(a shift along the orbit); it is orbitally stable when all the others lie
inside the unit circle. With the phase regulation of Eq. 5 the system is
forced at period T, has no trivial multiplier, and every multiplier must lie
inside the unit circle.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from cpg_drake.cpg.network import (NUM_NEURONS, RecurrentNetwork,
                               SimulateNetwork, TargetTrajectory)


@dataclasses.dataclass(frozen=True)
class LimitCycle:
    """A measured free-running cycle.

    Attributes:
        period: Measured period (s).
        amplitudes: First-harmonic amplitude of each neuron, shape (8,).
        phases_deg: First-harmonic phase of each neuron, x ≈ A cos(ωt + p),
            relative to neuron 1, in [0, 360), shape (8,).
        phase_errors_deg: Phase of each neuron minus its target's (cos φ_1i
            for 1..4, sin φ_1i for 5..8), relative to neuron 1, wrapped to
            [-180, 180), shape (8,).
        amplitude_errors: amplitudes - 1, shape (8,).
        x_on_cycle: A state on the cycle (neuron 1 crossing zero upwards).
        oscillating: False if the network settled to a fixed point.
    """

    period: float
    amplitudes: np.ndarray
    phases_deg: np.ndarray
    phase_errors_deg: np.ndarray
    amplitude_errors: np.ndarray
    x_on_cycle: np.ndarray
    oscillating: bool

    def max_leg_phase_error_deg(self) -> float:
        """Worst phase-lag error of the output neurons 1..4 (degrees)."""
        return float(np.max(np.abs(self.phase_errors_deg[:4])))

    def max_leg_amplitude_error(self) -> float:
        """Worst relative amplitude error of the output neurons 1..4."""
        return float(np.max(np.abs(self.amplitude_errors[:4])))

    def Summary(self) -> dict:
        """Plain data for JSON."""
        return {
            "period_s": self.period,
            "amplitudes": self.amplitudes.round(5).tolist(),
            "phases_deg": self.phases_deg.round(3).tolist(),
            "max_leg_phase_error_deg": self.max_leg_phase_error_deg(),
            "max_leg_amplitude_error": self.max_leg_amplitude_error(),
            "oscillating": self.oscillating,
        }


def MeasureLimitCycle(network: RecurrentNetwork, x0=None,
                      transient_periods: float = 12.0,
                      measure_periods: int = 4,
                      steps_per_period: int = 400) -> LimitCycle:
    """Runs the network free (R = 0) and measures its cycle.

    Starts from the target state at t = 0 unless ``x0`` is given.
    """
    T0 = network.period
    dt = T0 / steps_per_period
    if x0 is None:
        x0 = TargetTrajectory(0.0, network.phase_offsets, T0)
    duration = (transient_periods + measure_periods + 2) * T0
    t, X = SimulateNetwork(network, x0, duration, dt)
    tail = t >= transient_periods * T0
    t, X = t[tail], X[tail]
    ref = 0
    spread = X[:, ref].max() - X[:, ref].min()
    crossings = _UpwardCrossings(t, X[:, ref])
    if spread < 1e-3 or crossings.size < measure_periods + 1:
        zeros = np.zeros(NUM_NEURONS)
        return LimitCycle(period=float("inf"), amplitudes=zeros,
                          phases_deg=zeros, phase_errors_deg=zeros + 180.0,
                          amplitude_errors=zeros - 1.0, x_on_cycle=X[-1],
                          oscillating=False)
    periods = np.diff(crossings)
    period = float(np.mean(periods[-measure_periods:]))
    t_start = crossings[-measure_periods - 1]
    t_end = crossings[-1]
    window = (t >= t_start) & (t <= t_end)
    tw, Xw = t[window] - t_start, X[window]
    w = 2.0 * np.pi / period
    # Least-squares fit of the first harmonics (plus a few more to keep the
    # fundamental clean of leakage from the tanh distortion).
    cols = [np.ones_like(tw)]
    for n in range(1, 6):
        cols += [np.cos(n * w * tw), np.sin(n * w * tw)]
    A = np.stack(cols, axis=1)
    coef, *_ = np.linalg.lstsq(A, Xw, rcond=None)
    ac, bs = coef[1], coef[2]
    amplitudes = np.hypot(ac, bs)
    phases = np.degrees(np.arctan2(-bs, ac))
    rel = np.mod(phases - phases[0], 360.0)
    psi = 360.0 * np.asarray(network.phase_offsets)
    target = np.concatenate([psi, psi - 90.0])
    target_rel = target - target[0]
    err = np.mod(rel - target_rel + 180.0, 360.0) - 180.0
    x_on = _InterpolateState(t, X, crossings[-1])
    return LimitCycle(period=period, amplitudes=amplitudes, phases_deg=rel,
                      phase_errors_deg=err, amplitude_errors=amplitudes - 1.0,
                      x_on_cycle=x_on, oscillating=True)


def FloquetMultipliers(network: RecurrentNetwork,
                       cycle: LimitCycle | None = None,
                       steps_per_period: int = 2000) -> np.ndarray:
    """Floquet multipliers of the free-running cycle, sorted by modulus.

    The monodromy matrix is Φ(T) of Φ̇ = (∂f/∂x)(x(t)) Φ, Φ(0) = I, along
    the cycle through ``cycle.x_on_cycle``, integrated with RK4 jointly with
    the state. One multiplier is ≈ 1 (the trivial one).
    """
    if cycle is None:
        cycle = MeasureLimitCycle(network)
    if not cycle.oscillating:
        raise ValueError("The network has no limit cycle (it settles to a "
                         "fixed point); Floquet multipliers are undefined")
    M = _Monodromy(lambda t, x: network.Derivatives(x),
                   lambda t, x: network.StateJacobian(x),
                   cycle.x_on_cycle, cycle.period, steps_per_period)
    mult = np.linalg.eigvals(M)
    return mult[np.argsort(-np.abs(mult))]


def RegulatedFloquetMultipliers(network: RecurrentNetwork, regulation: float,
                                period: float | None = None,
                                transient_periods: int = 20,
                                steps_per_period: int = 2000) -> np.ndarray:
    """Multipliers of the network forced by the Eq. 5 regulation.

    R_i = c (cos φ_1i - x_i) on neurons 1..4 makes the system T-periodic;
    after a transient its orbit is the forced cycle, and every multiplier
    of the monodromy over T must lie inside the unit circle.
    """
    T = network.period if period is None else period
    offsets = network.phase_offsets
    mask = np.zeros(NUM_NEURONS)
    mask[:4] = 1.0

    def R(t, x):
        d = TargetTrajectory(t, offsets, T)
        return regulation * mask * (d - x)

    def f(t, x):
        return network.Derivatives(x, R(t, x), T)

    def J(t, x):
        rates = network.Rates(T)
        return network.StateJacobian(x, T) - np.diag(rates * regulation * mask)

    x0 = TargetTrajectory(0.0, offsets, T)
    _, X = SimulateNetwork(network, x0, transient_periods * T,
                           T / steps_per_period, T, input_fn=R)
    M = _Monodromy(f, J, X[-1], T, steps_per_period,
                   t0=transient_periods * T)
    mult = np.linalg.eigvals(M)
    return mult[np.argsort(-np.abs(mult))]


def UnitFloquetMultipliers(network: RecurrentNetwork, regulation: float,
                           coupling_per_s: float = 0.0,
                           period: float | None = None,
                           phase_offsets=None, transient_periods: int = 20,
                           steps_per_period: int = 2000) -> np.ndarray:
    """Multipliers of a whole CpgUnit's cycle: the 8 neurons regulated by
    Eq. 5 toward the legs' oscillators, and the 4 oscillator phases ψ_i
    with the inter-leg coupling of ``cpg_drake.cpg.phase_coupling`` (0:
    the paper's independent clocks).

    The 12-dimensional system is autonomous, so one multiplier is 1 (the
    common phase). Without coupling three more are 1: a shift of one leg's
    oscillator phase stays (the gait's phase relations are neutral, not
    restored); with coupling k they are about exp(-k T).
    """
    from cpg_drake.cpg.phase_coupling import PhaseCoupling
    T = network.period if period is None else period
    offsets = np.asarray(network.phase_offsets if phase_offsets is None
                         else phase_offsets, dtype=float)
    omega = 2.0 * np.pi / T
    mask = np.zeros(NUM_NEURONS)
    mask[:4] = 1.0

    def f(t, z):
        x, psi = z[:NUM_NEURONS], z[NUM_NEURONS:]
        R = np.zeros(NUM_NEURONS)
        R[:4] = regulation * (np.cos(psi) - x[:4])
        xdot = network.Derivatives(x, R, T)
        psidot = omega + PhaseCoupling(psi, offsets, coupling_per_s)
        return np.concatenate([xdot, psidot])

    def J(t, z, h=1e-6):
        n = z.size
        out = np.empty((n, n))
        for k in range(n):
            e = np.zeros(n)
            e[k] = h
            out[:, k] = (f(t, z + e) - f(t, z - e)) / (2 * h)
        return out

    psi0 = 2.0 * np.pi * offsets
    z = np.concatenate([np.cos(psi0), np.sin(psi0), psi0])
    dt = T / steps_per_period
    for k in range(transient_periods * steps_per_period):
        k1 = f(0, z)
        k2 = f(0, z + dt / 2 * k1)
        k3 = f(0, z + dt / 2 * k2)
        k4 = f(0, z + dt * k3)
        z = z + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    M = _Monodromy(f, J, z, T, steps_per_period)
    mult = np.linalg.eigvals(M)
    return mult[np.argsort(-np.abs(mult))]


def _Monodromy(f, J, x0, period, steps, t0=0.0):
    n = x0.size
    dt = period / steps
    x = np.array(x0, dtype=float)
    P = np.eye(n)
    t = t0
    for _ in range(steps):
        k1x, k1p = f(t, x), J(t, x) @ P
        xa, pa = x + dt / 2 * k1x, P + dt / 2 * k1p
        k2x, k2p = f(t + dt / 2, xa), J(t + dt / 2, xa) @ pa
        xb, pb = x + dt / 2 * k2x, P + dt / 2 * k2p
        k3x, k3p = f(t + dt / 2, xb), J(t + dt / 2, xb) @ pb
        xc, pc = x + dt * k3x, P + dt * k3p
        k4x, k4p = f(t + dt, xc), J(t + dt, xc) @ pc
        x = x + dt / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
        P = P + dt / 6 * (k1p + 2 * k2p + 2 * k3p + k4p)
        t += dt
    return P


def _UpwardCrossings(t, y):
    idx = np.flatnonzero((y[:-1] < 0.0) & (y[1:] >= 0.0))
    frac = -y[idx] / (y[idx + 1] - y[idx])
    return t[idx] + frac * (t[idx + 1] - t[idx])


def _InterpolateState(t, X, tc):
    k = int(np.searchsorted(t, tc)) - 1
    k = min(max(k, 0), t.size - 2)
    s = (tc - t[k]) / (t[k + 1] - t[k])
    return (1 - s) * X[k] + s * X[k + 1]
